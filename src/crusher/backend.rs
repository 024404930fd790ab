//! Which engine steps the crusher: the CPU reference engine or the device. The crusher owns
//! its [`Backend`], chosen once from the user's [`BackendChoice`] ([`Crusher::choose_backend`]);
//! [`Crusher::advance_to`] is the one advance every caller (run, sweep, the FMU) uses, and the
//! backend's [`Selection`] says which engine runs, on which adapter, and why it differs from
//! what was asked when it does.

use super::sim::Crusher;
use crate::gpu::engine::DeviceEngine;
use std::sync::{Arc, Mutex, MutexGuard};

pub use crate::gpu::select::{open_device, BackendChoice, Selection, BACKEND_NAMES};

/// The crusher's stepping backend: the selection, and the compiled device when it runs.
///
/// Clones share the compiled device: every advance puts the host state on the device when it
/// begins and brings it back when it ends, so a copy of the crusher (an FMU state) can step on
/// the same device after the original. A deserialized crusher has the CPU backend until one is
/// chosen again.
#[derive(Clone)]
pub struct Backend {
    selection: Selection,
    device: Option<Arc<Mutex<DeviceEngine>>>,
}

impl Default for Backend {
    fn default() -> Self {
        Backend::cpu()
    }
}

impl Backend {
    /// The CPU reference engine, as asked (no note).
    pub fn cpu() -> Self {
        Backend {
            selection: Selection::cpu(None),
            device: None,
        }
    }

    /// What was chosen: backend name, adapter and note.
    pub fn selection(&self) -> &Selection {
        &self.selection
    }

    /// "gpu on <adapter>" or "cpu".
    pub fn describe(&self) -> String {
        match (&self.device, &self.selection.adapter) {
            (Some(_), Some(a)) => format!("gpu on {a}"),
            (Some(_), None) => "gpu".into(),
            (None, _) => "cpu".into(),
        }
    }

    /// Whether the device steps the crusher.
    pub fn on_device(&self) -> bool {
        self.device.is_some()
    }

    /// Uploads of a crusher's state to the device so far, by every crusher sharing it (0 on
    /// the CPU, or when the device failed).
    pub fn uploads(&self) -> u64 {
        self.device
            .as_ref()
            .and_then(|d| lock(d).ok().map(|d| d.uploads))
            .unwrap_or(0)
    }

    /// The compiled device, when it steps the crusher.
    pub(super) fn device(&self) -> Option<Arc<Mutex<DeviceEngine>>> {
        self.device.clone()
    }
}

/// Lock the shared device for one advance.
pub(super) fn lock(dev: &Mutex<DeviceEngine>) -> Result<MutexGuard<'_, DeviceEngine>, String> {
    dev.lock()
        .map_err(|_| "the device failed in an earlier advance".to_string())
}

impl Crusher {
    /// Choose the engine that steps this crusher from `choice` (see [`open_device`]): the
    /// device for a scene it can run when an adapter opens and the step compiles, the CPU
    /// otherwise, with the reason in the selection's note. Returns the selection.
    pub fn choose_backend(&mut self, choice: BackendChoice) -> &Selection {
        if let (Some(why), true) = (self.cpu_only(), choice != BackendChoice::Cpu) {
            self.backend = Backend {
                selection: Selection::cpu(Some(format!(
                    "the device cannot run this scene: {why}; running on the CPU"
                ))),
                device: None,
            };
            return &self.backend.selection;
        }
        let (selection, device) = open_device(choice, &self.engine, self.cells_when_full());
        self.backend = Backend {
            selection,
            device: device.map(|d| Arc::new(Mutex::new(d))),
        };
        &self.backend.selection
    }

    /// Why only the CPU can step this scene, if it cannot run on the device: the device
    /// step neither swaps whole rocks for their cells (checked after every step, within a
    /// batch of device steps) nor refines crumbling cells (the beds of sub-cells exhaust
    /// lavapipe's loop budget, and no GPU has run them yet: docs/gpu.md).
    pub fn cpu_only(&self) -> Option<&'static str> {
        let f = &self.scene.fidelity;
        match (f.whole_rocks, f.refine_into > 0) {
            (true, true) => {
                Some("it swaps whole rocks for their cells and refines crumbling cells")
            }
            (true, false) => Some("it swaps whole rocks for their cells"),
            (false, true) => Some("it refines crumbling cells"),
            (false, false) => None,
        }
    }

    /// The backend that steps this crusher.
    pub fn backend(&self) -> &Backend {
        &self.backend
    }

    /// Step this crusher on `backend` from now on (a restored copy keeps the instance's).
    pub fn set_backend(&mut self, backend: Backend) {
        self.backend = backend;
    }
}
