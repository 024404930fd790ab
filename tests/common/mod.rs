//! Helpers shared by the integration tests.
// Each test crate uses its own part of these helpers.
#![allow(dead_code)]

pub mod importer;
pub mod refine;

use conecrusher::dem::Material;
use conecrusher::geom::V3;
use conecrusher::gpu::context::Gpu;

/// The device for the GPU tests (lavapipe in CI), or why there is none.
pub fn gpu() -> Result<Gpu, String> {
    Gpu::open().map_err(|e| format!("the GPU tests need an adapter (lavapipe): {e}"))
}

/// A backend that steps `c` on the device (lavapipe in CI), or why there is none: the
/// crusher's own selection asked for `gpu`, on a copy, so `c` stays on its backend.
pub fn device_backend(
    c: &conecrusher::crusher::Crusher,
) -> Result<conecrusher::crusher::Backend, String> {
    let mut probe = c.clone();
    let s = probe
        .choose_backend(conecrusher::crusher::BackendChoice::Gpu)
        .clone();
    if !probe.backend().on_device() {
        return Err(format!(
            "the GPU tests need an adapter (lavapipe): {}",
            s.note.unwrap_or_default()
        ));
    }
    Ok(probe.backend().clone())
}

/// An empty granite engine (linear softening) with gravity `g` and `t` registered; returns
/// the engine and the template's first shape.
pub fn granite_engine(
    t: &conecrusher::rock::RockTemplate,
    g: V3,
) -> Result<(conecrusher::dem::Engine, u32), String> {
    let cfg = conecrusher::dem::EngineConfig {
        law: "linear-softening".into(),
        gravity: g,
        ..conecrusher::dem::EngineConfig::default()
    };
    let mut e =
        conecrusher::dem::Engine::new(Material::granite(), cfg).map_err(|x| x.to_string())?;
    let first = e.register_template(t);
    Ok((e, first))
}

/// How a clearance from a wall is measured.
#[derive(Clone, Copy)]
pub enum Clearance {
    /// From the wall's surface.
    Surface,
    /// As the contact law measures it: from the tangent plane at the wall's point nearest the
    /// cell's centroid (on a tightly curved wall, a big cell reaches that plane well before
    /// the surface).
    TangentPlane,
}

/// Lower every body of `e` together (by at most `reach`, m) until the nearest cell vertex is
/// `gap` (m) from wall `wall`, measured as `how` says (bisection).
pub fn lower_to_clearance(
    e: &mut conecrusher::dem::Engine,
    wall: usize,
    gap: f64,
    reach: f64,
    how: Clearance,
) {
    let clearance = |e: &conecrusher::dem::Engine, dz: f64| {
        let b = &e.bodies;
        let w = &e.walls[wall];
        let down = V3::new(0.0, 0.0, dz);
        (0..b.len())
            .flat_map(|i| {
                let (p, n, _) = w.tangent_plane(&(b.pos[i] - down));
                let shape = &e.shapes.shapes[b.shape[i] as usize];
                shape.poly.vertices.iter().map(move |v| {
                    let x = b.pos[i] + b.quat[i] * (v * b.scale[i]) - down;
                    match how {
                        Clearance::Surface => w.distance(&x),
                        Clearance::TangentPlane => n.dot(&(x - p)),
                    }
                })
            })
            .fold(f64::INFINITY, f64::min)
    };
    let (mut lo, mut hi) = (0.0, reach);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if clearance(e, mid) > gap {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    for p in e.bodies.pos.iter_mut() {
        p.z -= lo;
    }
}

/// The four-node face bond between two cubes of half-size `h` (m), body `a` centred at
/// (−h, 0, 0) and `b` at (+h, 0, 0), across their shared face x = 0, with tensile and shear
/// strengths `strength_n`, `strength_t` (Pa).
pub fn cube_face_bond(
    a: usize,
    b: usize,
    h: f64,
    strength_n: f64,
    strength_t: f64,
) -> conecrusher::dem::bonds::FaceBond {
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    conecrusher::dem::bonds::FaceBond {
        i: a as u32,
        j: b as u32,
        area: 4.0 * h * h,
        length: 2.0 * h,
        normal_i: V3::x(),
        normal_j: -V3::x(),
        nodes: corners
            .iter()
            .map(|&(y, z)| (V3::new(h, y * h, z * h), V3::new(-h, y * h, z * h)))
            .collect(),
        strength_n,
        strength_t,
    }
}
