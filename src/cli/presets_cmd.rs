//! `conecrusher presets [SCENE.json] [--json]`: the scene's named fidelity presets, each with
//! its three settings and what the scene's sweep measured there.

use super::run_cmd::shared::JSON;
use super::run_cmd::split_scene;
use super::{emit, Command};
use conecrusher::crusher::Scene;

/// `presets`'s flags.
pub const PRESETS: Command = Command {
    name: "presets",
    args: "[SCENE.json]",
    flags: &[JSON],
};

/// Run the command.
pub fn run(args: &[String]) -> Result<(), String> {
    let (path, rest) = split_scene(args);
    let f = PRESETS.parse(rest)?;
    let scene = match &path {
        Some(p) => Scene::from_file(p)?,
        None => Scene::lab(),
    };
    emit(f.has("json"), &scene.presets, || {
        if scene.presets.is_empty() {
            say!("scene '{}' names no presets", scene.name);
            return;
        }
        let fid = &scene.fidelity;
        say!(
            "scene '{}' (its own fidelity: {} cells per rock, material scale {}, safety {})",
            scene.name,
            fid.cells_per_rock,
            fid.material_scale,
            fid.time_step_safety
        );
        // Cheapest first: fewer cells, softer rock, a longer step.
        let mut list: Vec<_> = scene.presets.iter().collect();
        list.sort_by(|a, b| {
            let key = |p: &conecrusher::crusher::preset::Preset| {
                (p.cells_per_rock, p.material_scale, -p.time_step_safety)
            };
            key(a.1)
                .partial_cmp(&key(b.1))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        for (name, p) in list {
            say!(
                "{name:>8}: {} cells per rock, material scale {}, safety {}\n{:>10}{}",
                p.cells_per_rock,
                p.material_scale,
                p.time_step_safety,
                "",
                p.measured
            );
        }
    })
}
