//! The device's cell–cell overlap where f32 clipping is hardest: two cells that shared a face
//! (the two sides of an opened crack), put back against each other with penetrations from
//! −10 nm (apart) to 1 µm and tilts from 0 to 10 µrad, so that one cell's face lies within
//! rounding of the other's plane. Reference: the CPU's f64 clip (`poly_poly`) of the cells
//! as the device holds them (positions and orientations rounded to f32), so what is compared
//! is the clip itself. Asserted: every overlap within the face's area × 1 nm (what 1 nm of
//! penetration over the whole face would add), and the two forces of every pair exact
//! opposites (each pair is computed once). Before the clip's apex moved into the overlap's
//! slab, a face decided by rounding added up to its area × a quarter of the cell's size
//! (1.8e-9 m³ for 5 mm cells, ~1e5 times this bound) and the two cells of a pair could see
//! different overlaps.

use conecrusher::bench::specimen;
use conecrusher::dem::contact::narrow::{poly_poly, WorldPoly};
use conecrusher::dem::{Material, Motion};
use conecrusher::geom::V3;
use conecrusher::gpu::engine::DeviceEngine;
use conecrusher::rock::HullSpec;
use nalgebra::{Unit, UnitQuaternion};

mod common;

/// A placed cell: position, orientation, shape, scale.
type Placed = (V3, UnitQuaternion<f64>, u32, f64);

/// `p` as the device holds it: position and orientation rounded to f32.
fn as_f32((x, q, s, k): Placed) -> Placed {
    let q32 = q.into_inner().cast::<f32>().cast::<f64>();
    (
        x.cast::<f32>().cast::<f64>(),
        UnitQuaternion::from_quaternion(q32),
        s,
        k,
    )
}

/// An 8-cell granite rock of 12 mm (cells of ~5 mm), bonded: the cells and their shapes.
fn small_rock() -> Result<conecrusher::dem::Engine, String> {
    let (rock, _) = specimen(
        &HullSpec::irregular(0.012),
        8,
        5,
        "linear-softening",
        0.5,
        &Material::granite(),
        UnitQuaternion::identity(),
    )?;
    Ok(rock)
}

/// `rock`'s engine (shapes, material, settings) with its bodies and bonds taken out, and
/// gravity `g`.
fn emptied(rock: &conecrusher::dem::Engine, g: V3) -> conecrusher::dem::Engine {
    let mut e = rock.clone();
    e.remove_bodies(&vec![true; e.bodies.len()]);
    e.config.gravity = g;
    e
}

/// One device step of `e` from its bodies as placed: prepared, with the forces prepare() found
/// cleared (they would move the cells in the first half kick), so the step's contacts are
/// evaluated where the cells were put (turned only by their own spin); the bodies read back.
fn first_step(
    e: &mut conecrusher::dem::Engine,
    gpu: conecrusher::gpu::context::Gpu,
) -> Result<conecrusher::gpu::engine::DeviceBodies, String> {
    e.prepare().map_err(|x| x.to_string())?;
    e.bodies.force.iter_mut().for_each(|f| *f = V3::zeros());
    e.bodies.torque.iter_mut().for_each(|t| *t = V3::zeros());
    let mut dev = DeviceEngine::from_engine(e, gpu)?;
    dev.step(1)?;
    dev.read()
}

#[test]
fn cells_meeting_through_nearly_coplanar_faces_overlap_as_the_f64_clip_says() -> Result<(), String>
{
    let gpu = common::gpu()?;
    let rock = small_rock()?;
    let b = &rock.bodies;
    let (i, j) = rock.bonds.face_bodies[0];
    let (i, j) = (i as usize, j as usize);
    let world = |k: usize| {
        let sh = &rock.shapes.shapes[b.shape[k] as usize];
        WorldPoly::new(
            sh,
            &b.pos[k],
            &b.quat[k].to_rotation_matrix().into_inner(),
            b.scale[k],
        )
    };
    // The shared face: a face of i whose plane is a face plane of j, facing the other way.
    let (wi, wj) = (world(i), world(j));
    let face =
        wi.poly
            .faces
            .iter()
            .find(|f| {
                wj.poly.faces.iter().any(|g| {
                    f.normal.dot(&g.normal) < -0.999_999 && (f.offset + g.offset).abs() < 1e-9
                })
            })
            .ok_or("no shared face between the bonded cells")?;
    let n = face.normal;
    let pivot =
        face.verts.iter().map(|&v| wi.poly.vertices[v]).sum::<V3>() / face.verts.len() as f64;
    let area = {
        let v: Vec<V3> = face.verts.iter().map(|&k| wi.poly.vertices[k]).collect();
        (1..v.len() - 1)
            .map(|k| (v[k] - v[0]).cross(&(v[k + 1] - v[0])))
            .sum::<V3>()
            .norm()
            * 0.5
    };
    // Trials: j pushed into i by `depth` along the face normal and turned by `tilt` about an
    // axis in the face through its centroid; each trial pair 40 mm from the last.
    let t1 = Unit::new_normalize(n.cross(&V3::new(0.3, -0.5, 0.8)));
    let t2 = Unit::new_normalize(n.cross(&t1));
    let mut pairs: Vec<(Placed, Placed)> = Vec::new();
    for depth in [-1e-8, 0.0, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6] {
        for tilt in [0.0, 1e-7, 1e-6, 1e-5] {
            for axis in [t1, t2] {
                let shift = V3::new(0.04 * pairs.len() as f64, 0.03, 0.05);
                let r = UnitQuaternion::from_axis_angle(&axis, tilt);
                let pj = pivot + r * (b.pos[j] - pivot) - n * depth;
                pairs.push((
                    as_f32((b.pos[i] + shift, b.quat[i], b.shape[i], b.scale[i])),
                    as_f32((pj + shift, r * b.quat[j], b.shape[j], b.scale[j])),
                ));
            }
        }
    }
    let mut e = emptied(&rock, V3::zeros());
    for (p, q) in &pairs {
        for &(x, r, s, k) in [p, q] {
            e.add_body(s, x, r, k, Motion::Dynamic);
        }
    }
    // Without gravity the first step evaluates the contacts where they were put.
    let d = first_step(&mut e, gpu)?;
    let (mut worst, mut touching) = (0.0f64, 0);
    for (t, (p, q)) in pairs.iter().enumerate() {
        let place = |&(x, r, s, k): &Placed| {
            WorldPoly::new(
                &e.shapes.shapes[s as usize],
                &x,
                &r.to_rotation_matrix().into_inner(),
                k,
            )
        };
        let want = poly_poly(&place(p), &place(q)).map_or(0.0, |g| g.volume);
        let (a, c) = (2 * t, 2 * t + 1);
        let got = d.cell_overlap[a];
        assert_eq!(
            got, d.cell_overlap[c],
            "trial {t}: the pair's two overlaps differ"
        );
        let sum = d.force[a] + d.force[c];
        assert!(
            sum.norm() <= 1e-6 * d.force[a].norm(),
            "trial {t}: forces {:?} and {:?} are not opposite",
            d.force[a],
            d.force[c]
        );
        touching += usize::from(want > 0.0);
        worst = worst.max((got - want).abs() / area);
        assert!(
            (got - want).abs() <= area * 1e-9,
            "trial {t}: device overlap {got:.4e} m³, f64 clip {want:.4e} m³ (face {area:.3e} m²)"
        );
    }
    eprintln!(
        "{} trials ({touching} overlapping), face {area:.3e} m²: worst |ΔV| / area {worst:.3e} m",
        pairs.len()
    );
    assert!(touching > pairs.len() / 2, "most trials overlap");
    Ok(())
}

/// Cells spinning at 200 rad/s with their lowest vertex put from 1 pm to 1 µm into a plane
/// wall (below f32's rounding of their positions for the shallow ones, so the depths spread):
/// overlaps from f32's rounding level up. The contact force acts at a point of the overlap,
/// inside the cell, so the torque it exerts about the centroid is at most the force times
/// the cell's bounding radius; asserted for every cell. (Where an overlap is at rounding
/// level its first moment over its volume is a ratio of rounding errors; unguarded, that
/// point once lay far outside a cell spinning against the mantle in the lab crusher, which
/// gained 7e2 J in one step. These cells did not reach that case with the guard removed; the
/// lab run to 1 s is the end-to-end check.) Each overlap is checked against the CPU's f64 cut
/// of the same cell as the device holds it: within the cell's bottom area × 1 nm, and within
/// 5% where the overlap exceeds 1e-18 m³ (measured: 2.3%; with the tetrahedra's apex at the
/// centre's projection, as before, small overlaps were off by up to 48%); and the contact
/// forces (mostly damping and friction of the spinning cells) against the CPU engine's at the
/// same state, within 10% where over 1e-4 N (measured: 4.4%).
#[test]
fn a_grazing_wall_contact_acts_at_a_point_of_the_cell() -> Result<(), String> {
    use conecrusher::dem::contact::narrow::poly_halfspace;
    use conecrusher::dem::walls::Wall;
    let gpu = common::gpu()?;
    let rock = small_rock()?;
    let mut e = emptied(&rock, V3::new(0.0, 0.0, -9.81));
    // Exact in f32, as the device holds it.
    let wall_point = V3::new(0.3125, -0.125, 0.1875);
    e.add_wall(Wall::plane("floor", wall_point, V3::z()));
    let mut placed: Vec<Placed> = Vec::new();
    for (t, depth) in [1e-12, 1e-11, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6]
        .iter()
        .enumerate()
    {
        for turn in 0..8 {
            let k = t * 8 + turn;
            let shape = rock.bodies.shape[turn % rock.bodies.len()];
            let scale = rock.bodies.scale[turn % rock.bodies.len()];
            let q = UnitQuaternion::from_euler_angles(
                0.7 * k as f64,
                1.3 * turn as f64,
                0.4 * t as f64,
            );
            let low = rock.shapes.shapes[shape as usize]
                .poly
                .vertices
                .iter()
                .map(|v| (q * (v * scale)).z)
                .fold(f64::INFINITY, f64::min);
            let x = wall_point + V3::new(0.02 * k as f64, 0.0, -low - depth);
            placed.push(as_f32((x, q, shape, scale)));
        }
    }
    for &(x, q, s, k) in &placed {
        let i = e.add_body(s, x, q, k, Motion::Dynamic);
        e.bodies.angvel[i] = V3::new(200.0, -120.0, 60.0);
    }
    let d = first_step(&mut e, gpu)?;
    let (mut worst_arm, mut worst_dv, mut worst_rel) = (0.0f64, 0.0f64, 0.0f64);
    for (i, &(_, _, s, k)) in placed.iter().enumerate() {
        let shape = &e.shapes.shapes[s as usize];
        let radius = shape.radius * k;
        let contact = d.force[i] - e.config.gravity * e.bodies.mass[i];
        let arm = d.torque[i].norm() / contact.norm().max(1e-300);
        if contact.norm() > 0.0 {
            worst_arm = worst_arm.max(arm / radius);
            assert!(
                arm <= 1.001 * radius,
                "cell {i}: torque {:.3e} N·m for a contact force {:.3e} N (arm {arm:.3e} m, \
                 radius {radius:.3e} m)",
                d.torque[i].norm(),
                contact.norm()
            );
        }
        // The same cell where the device holds it after the step (it moved by rounding).
        let cell = WorldPoly::new(
            shape,
            &d.pos[i],
            &d.quat[i].to_rotation_matrix().into_inner(),
            k,
        );
        let want = poly_halfspace(&cell, &wall_point, &V3::z()).map_or(0.0, |g| g.volume);
        let bottom = shape.volume.powf(2.0 / 3.0) * k * k;
        worst_dv = worst_dv.max((d.wall_overlap[i][0] - want).abs() / bottom);
        let got = d.wall_overlap[i][0];
        if want > 1e-18 {
            // Resolved in f32 (an edge ~30 nm deep and more): the volume itself.
            worst_rel = worst_rel.max((got - want).abs() / want);
        }
    }
    // The CPU's forces at the device's post-step state (the first half kick was zero, so the
    // velocities are still the initial ones): damping and friction dominate these contacts.
    let mut at = e.clone();
    at.bodies.pos = d.pos.clone();
    at.bodies.quat = d.quat.clone();
    at.prepare().map_err(|x| x.to_string())?;
    let mut worst_f = 0.0f64;
    for i in 0..placed.len() {
        let g = e.config.gravity * e.bodies.mass[i];
        let (want, got) = (at.bodies.force[i] - g, d.force[i] - g);
        if want.norm() > 1e-4 {
            worst_f = worst_f.max((want - got).norm() / want.norm());
        }
    }
    eprintln!(
        "{} cells: worst torque arm / radius {worst_arm:.3}, worst |ΔV| / area {worst_dv:.3e} m, \
         worst relative error of overlaps over 1e-18 m³ {worst_rel:.2e}, of contact forces over \
         1e-4 N {worst_f:.2e}",
        placed.len()
    );
    assert!(worst_dv < 1e-9, "overlap against the f64 cut");
    assert!(worst_rel < 0.05, "resolved overlaps against the f64 cut");
    assert!(worst_f < 0.1, "contact forces against the CPU's");
    Ok(())
}
