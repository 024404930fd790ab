//! The importer's log callback: errors and fatal errors are always reported; warnings and
//! events only with debug logging on and their category enabled.

use fmi_sys::fmi3::{
    fmi3InstanceEnvironment, fmi3LogMessageCallback, fmi3Status, fmi3Status_fmi3Error,
    fmi3Status_fmi3Fatal, fmi3Status_fmi3OK, fmi3Status_fmi3Warning,
};
use std::ffi::CString;

/// Log categories of modelDescription.xml.
pub const CATEGORIES: &[&str] = &[
    "logStatusWarning",
    "logStatusError",
    "logStatusFatal",
    "logEvents",
];

/// The importer's logger.
pub struct Logger {
    callback: fmi3LogMessageCallback,
    env: fmi3InstanceEnvironment,
    /// Debug logging on.
    pub on: bool,
    /// Categories enabled (all when the importer names none).
    pub enabled: Vec<String>,
}

impl Logger {
    /// A logger calling `callback` with `env`.
    pub fn new(callback: fmi3LogMessageCallback, env: fmi3InstanceEnvironment, on: bool) -> Self {
        Logger {
            callback,
            env,
            on,
            enabled: CATEGORIES.iter().map(|c| c.to_string()).collect(),
        }
    }

    /// Report `message` with `status` in `category`.
    pub fn log(&self, status: fmi3Status, category: &str, message: &str) {
        let always = status == fmi3Status_fmi3Error || status == fmi3Status_fmi3Fatal;
        let wanted = self.on && self.enabled.iter().any(|c| c == category);
        if !(always || wanted) {
            return;
        }
        let Some(cb) = self.callback else { return };
        let c = CString::new(category.replace('\0', " ")).unwrap_or_default();
        let m = CString::new(message.replace('\0', " ")).unwrap_or_default();
        // SAFETY: the importer's callback, with the environment it gave and two valid C
        // strings that outlive the call.
        unsafe { cb(self.env, status, c.as_ptr(), m.as_ptr()) };
    }

    /// Report an event (fmi3OK, category logEvents).
    pub fn event(&self, message: &str) {
        self.log(fmi3Status_fmi3OK, "logEvents", message);
    }

    /// The category of a status.
    pub fn category(status: fmi3Status) -> &'static str {
        match status {
            s if s == fmi3Status_fmi3Warning => "logStatusWarning",
            s if s == fmi3Status_fmi3Error => "logStatusError",
            s if s == fmi3Status_fmi3Fatal => "logStatusFatal",
            _ => "logEvents",
        }
    }
}
