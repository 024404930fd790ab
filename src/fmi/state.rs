//! Serialized FMU states: a header line naming the format and this FMU's instantiation token,
//! then the whole [`Core`] (the mode and time, and the model: settings, scene, machine, every
//! array of the engine, feed, sensors and products) as JSON with exact float round trips, plus the folders the scenes were
//! read from (which a scene does not serialize). The few fields that may hold an infinite
//! value are written as strings ([`crate::io::json_float`]); [`to_bytes`] reads its result
//! back before handing it out, so a state that would not restore is an error, never a file.
//!
//! The bond law is taken from the registry by name when the state is read, as a clone does.

use super::model::Core;
use super::variables::INSTANTIATION_TOKEN;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// First line of a serialized state.
const MAGIC: &str = "ConeCrusher FMU state v3";

#[derive(Serialize, Deserialize)]
struct Envelope {
    token: String,
    scene_dir: Option<PathBuf>,
    sim_scene_dir: Option<PathBuf>,
    core: Core,
}

/// The bytes of `core`.
pub fn to_bytes(core: &Core) -> Result<Vec<u8>, String> {
    let env = Envelope {
        token: INSTANTIATION_TOKEN.to_string(),
        scene_dir: core.model.scene.base_dir.clone(),
        sim_scene_dir: core
            .model
            .sim
            .as_ref()
            .and_then(|s| s.dem())
            .and_then(|s| s.scene.base_dir.clone()),
        core: core.clone(),
    };
    let mut out = format!("{MAGIC}\n").into_bytes();
    serde_json::to_writer(&mut out, &env).map_err(|e| format!("serializing the state: {e}"))?;
    from_bytes(&out).map_err(|e| format!("the serialized state does not read back: {e}"))?;
    Ok(out)
}

/// A state from bytes made by [`to_bytes`] (by this FMU: the token must match).
pub fn from_bytes(b: &[u8]) -> Result<Core, String> {
    let head = format!("{MAGIC}\n");
    let body = b
        .strip_prefix(head.as_bytes())
        .ok_or_else(|| format!("not a serialized state of this FMU (expected '{MAGIC}')"))?;
    let env: Envelope =
        serde_json::from_slice(body).map_err(|e| format!("reading the state: {e}"))?;
    if env.token != INSTANTIATION_TOKEN {
        return Err(format!(
            "the state was saved by another FMU (token {}, this is {INSTANTIATION_TOKEN})",
            env.token
        ));
    }
    let mut core = env.core;
    core.model.scene.base_dir = env.scene_dir;
    if let Some(sim) = core.model.sim.as_mut().and_then(|s| s.dem_mut()) {
        sim.relink(env.sim_scene_dir)
            .map_err(|e| format!("reading the state: {e}"))?;
    }
    Ok(core)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi::model::Instance;
    use std::path::Path;

    fn stepped(t: f64) -> Result<Instance, String> {
        let res = Path::new(env!("CARGO_MANIFEST_DIR")).join("resources");
        let mut i = Instance::new("t", INSTANTIATION_TOKEN, &res)
            .map_err(|e| format!("instance: {e:?}"))?;
        i.enter_initialization(0.0)
            .map_err(|e| format!("enter: {e:?}"))?;
        i.exit_initialization()
            .map_err(|e| format!("exit: {e:?}"))?;
        i.do_step(0.0, t).map_err(|e| format!("step: {e:?}"))?;
        Ok(i)
    }

    #[test]
    fn a_state_read_back_steps_on_bit_identically() -> Result<(), String> {
        let mut a = stepped(0.25)?;
        let bytes = to_bytes(&a.state).map_err(|e| format!("serialize: {e:?}"))?;
        let mut b = stepped(0.01)?;
        let read = from_bytes(&bytes).map_err(|e| format!("deserialize: {e:?}"))?;
        b.set_state(&read)
            .map_err(|e| format!("set state: {e:?}"))?;
        let t = a.time();
        a.do_step(t, 0.05).map_err(|e| format!("a: {e:?}"))?;
        b.do_step(t, 0.05).map_err(|e| format!("b: {e:?}"))?;
        let (sa, sb) = (
            a.model()
                .sim
                .as_ref()
                .and_then(|s| s.dem())
                .ok_or("no DEM")?,
            b.model()
                .sim
                .as_ref()
                .and_then(|s| s.dem())
                .ok_or("no DEM")?,
        );
        assert!(!sa.engine.bodies.is_empty(), "rocks are in the machine");
        assert_eq!(sa.engine.bodies.pos, sb.engine.bodies.pos);
        assert_eq!(sa.engine.bodies.angvel, sb.engine.bodies.angvel);
        assert_eq!(a.model().outputs, b.model().outputs);
        assert_eq!(sa.engine.bodies.vel, sb.engine.bodies.vel);
        assert_eq!(sa.engine.bodies.quat, sb.engine.bodies.quat);
        assert_eq!(sa.engine.energy, sb.engine.energy);
        assert_eq!(sa.products, sb.products);
        assert_eq!(sa.feeder.fed, sb.feeder.fed);
        Ok(())
    }

    #[test]
    fn foreign_bytes_are_refused_with_a_reason() -> Result<(), String> {
        let e = from_bytes(b"hello").err().unwrap_or_default();
        assert!(e.contains("not a serialized state"), "{e}");
        let a = stepped(0.01)?;
        let mut bytes = to_bytes(&a.state).map_err(|e| format!("{e:?}"))?;
        bytes.truncate(bytes.len() / 2);
        let e = from_bytes(&bytes).err().unwrap_or_default();
        assert!(e.contains("reading the state"), "{e}");
        Ok(())
    }
}
