//! Named fidelity presets of a scene: coarse, medium and fine choices of cells per rock,
//! softened-rock factor and time-step safety, read off the scene's own speed–accuracy front
//! (`conecrusher sweep`, VALIDATION.md) and shipped in the scene file with what was measured
//! at each. A preset sets those three fields and nothing else; a flag or FMU parameter given
//! beside it still overrides its field.

use super::scene::Scene;
use serde::{Deserialize, Serialize};

/// One preset: the three fidelity settings and what the sweep measured there.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    /// Cells per feed rock.
    pub cells_per_rock: usize,
    /// Softened-rock factor s (`fidelity.material_scale`).
    pub material_scale: f64,
    /// Time step as a fraction of the critical estimate, in (0, 1].
    pub time_step_safety: f64,
    /// What the sweep measured at this point: its cost (wall s per simulated s, the machine)
    /// and its largest difference from the sweep's reference with the standard error, in
    /// words, as `conecrusher presets` prints it.
    pub measured: String,
}

impl Scene {
    /// The scene with preset `name` applied; an unknown name is refused with the scene's
    /// presets listed.
    pub fn apply_preset(&mut self, name: &str) -> Result<(), String> {
        let Some(p) = self.presets.get(name) else {
            let known: Vec<&str> = self.presets.keys().map(String::as_str).collect();
            return Err(if known.is_empty() {
                format!("preset '{name}': scene '{}' names no presets", self.name)
            } else {
                format!(
                    "preset '{name}' is not one of the presets of scene '{}': {}",
                    self.name,
                    known.join(", ")
                )
            });
        };
        let f = &mut self.fidelity;
        f.cells_per_rock = p.cells_per_rock;
        f.material_scale = p.material_scale;
        f.time_step_safety = p.time_step_safety;
        Ok(())
    }

    /// Check that every preset gives a valid scene (called by [`Scene::validate`], so a bad
    /// preset is refused when the file is read, not when it is picked).
    pub(crate) fn check_presets(&self) -> Result<(), String> {
        for name in self.presets.keys() {
            let mut s = self.clone();
            s.apply_preset(name)?;
            s.presets.clear();
            s.validate().map_err(|e| format!("preset '{name}': {e}"))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_preset_sets_its_three_fields_and_an_unknown_one_is_refused_with_the_list() {
        let mut s = Scene::lab();
        assert!(!s.presets.is_empty(), "the lab scene ships presets");
        let names: Vec<String> = s.presets.keys().cloned().collect();
        for n in &names {
            let p = s.presets[n].clone();
            let mut t = s.clone();
            t.apply_preset(n).unwrap();
            assert_eq!(t.fidelity.cells_per_rock, p.cells_per_rock);
            assert_eq!(t.fidelity.material_scale, p.material_scale);
            assert_eq!(t.fidelity.time_step_safety, p.time_step_safety);
            // Nothing else moves.
            t.fidelity = s.fidelity.clone();
            assert_eq!(t, s);
        }
        let e = s.apply_preset("ultra").unwrap_err();
        assert!(names.iter().all(|n| e.contains(n.as_str())), "{e}");
    }

    #[test]
    fn a_preset_outside_the_fields_ranges_is_refused_when_the_scene_is_read() {
        let mut v: serde_json::Value =
            serde_json::from_str(crate::crusher::scene::LAB_SCENE).unwrap();
        v["presets"]["coarse"]["time_step_safety"] = 1.5.into();
        let e = Scene::from_json(&v.to_string(), None).unwrap_err();
        assert!(
            e.contains("preset 'coarse'") && e.contains("time_step_safety"),
            "{e}"
        );
    }
}
