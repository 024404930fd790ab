//! Which backend runs a scene: `cpu`, `gpu` or `auto`. The CPU engine is the reference and
//! always available; the device runs a scene only when its step covers everything the scene
//! needs ([`DeviceEngine::supports`]) and an adapter opens. Otherwise the run falls back to
//! the CPU and the selection says why, so the physics is never a different one from what was
//! asked, only slower. `auto` keeps small scenes on the CPU, where the device's launch costs
//! outweigh its throughput.

use super::context::Gpu;
use super::engine::DeviceEngine;
use crate::dem::Engine;
use serde::Serialize;

/// Cells from which `auto` tries the device.
pub const AUTO_DEVICE_CELLS: usize = 20_000;

/// What the user asked for. `auto` takes only a hardware adapter: a software one (lavapipe)
/// runs the step slower than the CPU engine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendChoice {
    /// The CPU reference engine.
    Cpu,
    /// The device, falling back to the CPU (with the reason) when it cannot run the scene.
    Gpu,
    /// The device for large scenes it can run, the CPU otherwise.
    Auto,
}

/// The choices by name, as the CLI's `--backend` and the FMU's `backend` take them.
pub const BACKEND_NAMES: [&str; 3] = ["cpu", "gpu", "auto"];

impl std::str::FromStr for BackendChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "cpu" => Ok(BackendChoice::Cpu),
            "gpu" => Ok(BackendChoice::Gpu),
            "auto" => Ok(BackendChoice::Auto),
            other => Err(format!("backend must be cpu, gpu or auto, got '{other}'")),
        }
    }
}

/// The outcome of the selection.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Selection {
    /// "cpu" or "gpu".
    pub backend: &'static str,
    /// The adapter when the device runs (or was found), e.g. "llvmpipe (Vulkan, llvmpipe)".
    pub adapter: Option<String>,
    /// Why the choice differs from what was asked, when it does.
    pub note: Option<String>,
}

impl Selection {
    /// The CPU, with `note` saying why when it was not what was asked.
    pub fn cpu(note: Option<String>) -> Self {
        Selection {
            backend: "cpu",
            adapter: None,
            note,
        }
    }
}

/// [`select`] with the device opened by [`Gpu::open`] and its step compiled: the device to
/// run `engine` (a scene of `cells` cells at its fullest) on, or none and the CPU's selection
/// with the reason. Every caller that steps on a chosen backend (the crusher, the impact
/// bench) goes through here.
pub fn open_device(
    choice: BackendChoice,
    engine: &Engine,
    cells: usize,
) -> (Selection, Option<DeviceEngine>) {
    let (selection, gpu) = select(choice, engine, cells, Gpu::open);
    match gpu.map(DeviceEngine::new).transpose() {
        Ok(device) => (selection, device),
        Err(e) => (
            Selection::cpu(Some(format!(
                "the device step does not compile: {e}; running on the CPU"
            ))),
            None,
        ),
    }
}

/// Choose for `engine` (a scene of `cells` cells, counted as it will be at its fullest):
/// `open` opens the device (`Gpu::open` in use, a failing stand-in in tests of the fallback).
pub fn select(
    choice: BackendChoice,
    engine: &Engine,
    cells: usize,
    open: impl FnOnce() -> Result<Gpu, String>,
) -> (Selection, Option<Gpu>) {
    let cpu = |note: Option<String>, adapter: Option<String>| {
        (
            Selection {
                backend: "cpu",
                adapter,
                note,
            },
            None,
        )
    };
    match choice {
        BackendChoice::Cpu => cpu(None, None),
        BackendChoice::Auto if cells < AUTO_DEVICE_CELLS => cpu(
            Some(format!(
                "auto: {cells} cells is a small scene (below {AUTO_DEVICE_CELLS}), the CPU runs it"
            )),
            None,
        ),
        _ => {
            if let Err(why) = DeviceEngine::supports(engine) {
                return cpu(
                    Some(format!(
                        "the device cannot run this scene: {why}; running on the CPU"
                    )),
                    None,
                );
            }
            match open() {
                Ok(gpu)
                    if choice == BackendChoice::Auto
                        && gpu.info.device_type == wgpu::DeviceType::Cpu =>
                {
                    cpu(
                        Some(format!(
                            "auto: the only adapter, {}, is a software one, slower than the CPU \
                         engine; running on the CPU (ask for gpu to use it)",
                            gpu.adapter()
                        )),
                        None,
                    )
                }
                Ok(gpu) => (
                    Selection {
                        backend: "gpu",
                        adapter: Some(gpu.adapter()),
                        note: None,
                    },
                    Some(gpu),
                ),
                Err(why) => cpu(Some(format!("{why}; running on the CPU")), None),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::specimen;
    use crate::dem::Material;
    use crate::rock::HullSpec;
    use nalgebra::UnitQuaternion;

    fn rock() -> Result<Engine, String> {
        let (mut e, _) = specimen(
            &HullSpec::irregular(0.05),
            20,
            1,
            "linear-softening",
            0.5,
            &Material::granite(),
            UnitQuaternion::identity(),
        )?;
        e.prepare().map_err(|x| x.to_string())?;
        Ok(e)
    }

    fn no_adapter() -> Result<Gpu, String> {
        Gpu::open_with(wgpu::Backends::empty())
    }

    #[test]
    fn without_an_adapter_the_run_falls_back_to_the_cpu_and_says_why() -> Result<(), String> {
        let e = rock()?;
        for choice in [BackendChoice::Gpu, BackendChoice::Auto] {
            let (s, gpu) = select(choice, &e, 1_000_000, no_adapter);
            assert_eq!(s.backend, "cpu");
            assert!(gpu.is_none());
            let note = s.note.unwrap_or_default();
            assert!(
                note.contains("no GPU adapter") && note.contains("CPU"),
                "{note}"
            );
        }
        Ok(())
    }

    #[test]
    fn explicit_cpu_small_auto_and_unsupported_scenes_stay_on_the_cpu() -> Result<(), String> {
        let e = rock()?;
        let (s, _) = select(BackendChoice::Cpu, &e, 1_000_000, no_adapter);
        assert_eq!(
            s,
            Selection {
                backend: "cpu",
                adapter: None,
                note: None
            }
        );
        let (s, _) = select(BackendChoice::Auto, &e, 20, no_adapter);
        assert!(s.note.unwrap_or_default().contains("small scene"));
        let mut walled = rock()?;
        let platen = crate::dem::walls::Wall::plane(
            "platen",
            crate::geom::V3::zeros(),
            crate::geom::V3::z(),
        )
        .gyrating(crate::dem::walls::Gyration {
            nutation: 0.01,
            phase: 0.0,
            eccentric_speed: 1.0,
            spin: 0.0,
            spin_speed: 0.0,
        });
        walled.add_wall(platen);
        let (s, _) = select(BackendChoice::Gpu, &walled, 1_000_000, no_adapter);
        assert_eq!(s.backend, "cpu");
        assert!(s.note.unwrap_or_default().contains("platen"));
        Ok(())
    }

    #[test]
    fn a_supported_large_scene_runs_on_the_adapter() -> Result<(), String> {
        let e = rock()?;
        let (s, gpu) = select(BackendChoice::Gpu, &e, 1_000_000, Gpu::open);
        assert_eq!(s.backend, "gpu", "{:?}", s.note);
        let gpu = gpu.ok_or("no device")?;
        assert!(s.adapter.is_some());
        // auto takes a hardware adapter only; lavapipe (CI) is a software one.
        let software = gpu.info.device_type == wgpu::DeviceType::Cpu;
        let (s, _) = select(BackendChoice::Auto, &e, 1_000_000, Gpu::open);
        assert_eq!(
            s.backend,
            if software { "cpu" } else { "gpu" },
            "{:?}",
            s.note
        );
        if software {
            assert!(s.note.unwrap_or_default().contains("software"));
        }
        Ok(())
    }
}
