//! The library stays loaded, once an instance has been made, until the process ends.
//!
//! The engine's thread pools (`dem::pool`) run threads whose code is in this library, and a
//! rayon pool does not wait for its workers to end when it is dropped. An importer that
//! unloads the library after fmi3FreeInstance (fmpy does, with FreeLibrary on Windows) would
//! unmap that code under them: the unload runs the calling thread's thread-local
//! destructors, which drop its pool and wake the pool's worker to end, and the mapping goes
//! while the worker is still on its way out (seen under wine as a page fault at the
//! importer's exit, now and then, on a loaded machine). So the first instantiation pins the
//! library on Windows (GetModuleHandleExW with GET_MODULE_HANDLE_EX_FLAG_PIN): FreeLibrary
//! then leaves it mapped, and a later load in the same process finds it loaded. glibc does
//! not unload a library while thread-locals whose destructors it registered are alive (the
//! pools' are), so elsewhere nothing is done.

/// Keep this library mapped until the process ends (Windows; elsewhere a no-op); the reason
/// it could not, if it could not. Pins once; later calls give the first call's answer.
pub fn pin() -> Result<(), String> {
    imp::pin()
}

#[cfg(windows)]
mod imp {
    use std::ffi::c_void;
    use std::sync::OnceLock;

    /// GET_MODULE_HANDLE_EX_FLAG_PIN: the module stays loaded until the process ends.
    const PIN: u32 = 0x1;
    /// GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS: the module is the one holding this address.
    const FROM_ADDRESS: u32 = 0x4;

    #[link(name = "kernel32")]
    extern "system" {
        fn GetModuleHandleExW(flags: u32, name: *const u16, module: *mut *mut c_void) -> i32;
        fn GetLastError() -> u32;
    }

    pub fn pin() -> Result<(), String> {
        static PINNED: OnceLock<Result<(), String>> = OnceLock::new();
        PINNED
            .get_or_init(|| {
                let here = pin as *const () as *const u16;
                let mut module = std::ptr::null_mut();
                // SAFETY: with FROM_ADDRESS the name is an address inside this library (this
                // function), read by the call only to find the module; `module` is a valid
                // place for the handle.
                if unsafe { GetModuleHandleExW(PIN | FROM_ADDRESS, here, &mut module) } != 0 {
                    Ok(())
                } else {
                    // SAFETY: no arguments; reads this thread's last error code.
                    let code = unsafe { GetLastError() };
                    Err(format!(
                        "could not keep the FMU's library loaded (GetModuleHandleExW: error \
                         {code}): an importer that unloads it while its worker threads end may \
                         crash"
                    ))
                }
            })
            .clone()
    }
}

#[cfg(not(windows))]
mod imp {
    pub fn pin() -> Result<(), String> {
        Ok(())
    }
}
