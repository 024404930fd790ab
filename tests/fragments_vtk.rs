//! Fragments by union-find over intact bonds, with their sizes, and VTK snapshots.

use conecrusher::bench::{specimen, template};
use conecrusher::dem::{Engine, EngineConfig, Material};
use conecrusher::geom::V3;
use conecrusher::io::vtk::vtu_string;
use conecrusher::rng::Rng;
use conecrusher::rock::fragments::fragments;
use conecrusher::rock::HullSpec;
use nalgebra::UnitQuaternion;

fn box_engine(size: V3, cells: usize) -> Engine {
    let m = Material::granite();
    specimen(
        &HullSpec::Box { size },
        cells,
        3,
        "linear-softening",
        0.5,
        &m,
        UnitQuaternion::identity(),
    )
    .unwrap()
    .0
}

#[test]
fn intact_box_is_one_fragment_with_the_box_sizes() {
    let size = V3::new(0.02, 0.03, 0.05);
    let e = box_engine(size, 80);
    let f = fragments(&e.bodies, &e.bonds, &e.shapes);
    assert_eq!(f.len(), 1);
    let m = Material::granite();
    let vol = size.x * size.y * size.z;
    assert!((f[0].volume - vol).abs() / vol < 1e-9);
    assert!((f[0].mass - m.density * vol).abs() / (m.density * vol) < 1e-9);
    // Principal extents of a box are its edges; the sieve size is the middle one.
    assert!((f[0].extents[0] - 0.05).abs() < 1e-9 && (f[0].extents[2] - 0.02).abs() < 1e-9);
    assert!((f[0].sieve_size - 0.03).abs() < 1e-9);
    assert!((f[0].d_eq - (6.0 * vol / std::f64::consts::PI).cbrt()).abs() < 1e-12);
}

#[test]
fn cutting_every_bond_across_a_plane_gives_two_fragments_that_keep_the_mass() {
    let mut e = box_engine(V3::new(0.02, 0.02, 0.04), 80);
    let total: f64 = e.bodies.mass.iter().sum();
    for f in 0..e.bonds.face_count() {
        let (i, j) = e.bonds.face_bodies[f];
        if (e.bodies.pos[i as usize].z > 0.0) != (e.bodies.pos[j as usize].z > 0.0) {
            e.bonds.face_intact[f] = 0;
        }
    }
    let f = fragments(&e.bodies, &e.bonds, &e.shapes);
    assert_eq!(f.len(), 2);
    let sum: f64 = f.iter().map(|x| x.mass).sum();
    assert!((sum - total).abs() < 1e-12 * total);
    assert!(f.iter().all(|x| x
        .cells
        .iter()
        .all(|&c| (e.bodies.pos[c].z > 0.0) == (e.bodies.pos[x.cells[0]].z > 0.0))));
}

#[test]
fn vtu_snapshot_lists_every_cell_as_a_polyhedron() {
    let e = box_engine(V3::new(0.02, 0.02, 0.02), 12);
    let s = vtu_string(&e);
    assert!(s.starts_with("<?xml") && s.trim_end().ends_with("</VTKFile>"));
    assert!(s.contains(&format!("NumberOfCells=\"{}\"", e.bodies.len())));
    let block = |name: &str| -> Vec<i64> {
        let start = s.find(&format!("Name=\"{name}\"")).unwrap();
        let body = &s[s[start..].find('>').unwrap() + start + 1..];
        let end = body.find("</DataArray>").unwrap();
        body[..end]
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect()
    };
    let types = block("types");
    assert_eq!(types.len(), e.bodies.len());
    assert!(types.iter().all(|&t| t == 42));
    // Face stream: per cell [nfaces, (nverts, ids...)...]; its offsets end where the stream does.
    let faces = block("faces");
    let offs = block("faceoffsets");
    assert_eq!(*offs.last().unwrap() as usize, faces.len());
    let mut k = 0;
    for (c, &end) in offs.iter().enumerate() {
        let nf = faces[k] as usize;
        assert_eq!(
            nf,
            e.shapes.shapes[e.bodies.shape[c] as usize].poly.faces.len()
        );
        k += 1;
        for _ in 0..nf {
            k += 1 + faces[k] as usize;
        }
        assert_eq!(k, end as usize);
    }
}

#[test]
fn template_instances_scale_and_turn_like_rigid_copies() {
    let t = template(&HullSpec::irregular(0.05), 30, 5).unwrap();
    let mut e = Engine::new(Material::granite(), EngineConfig::default()).unwrap();
    let first = e.register_template(&t);
    let mut rng = Rng::new(2);
    let rot = UnitQuaternion::from_euler_angles(0.4, -1.1, 2.0);
    e.spawn_rock(
        &t,
        first,
        V3::zeros(),
        UnitQuaternion::identity(),
        1.0,
        V3::zeros(),
        V3::zeros(),
        &mut rng,
    )
    .unwrap();
    e.spawn_rock(
        &t,
        first,
        V3::new(1.0, 0.0, 0.0),
        rot,
        2.0,
        V3::zeros(),
        V3::zeros(),
        &mut rng,
    )
    .unwrap();
    // One shape table entry per template cell, shared by both instances.
    assert_eq!(e.shapes.shapes.len(), t.cells.len());
    let f = fragments(&e.bodies, &e.bonds, &e.shapes);
    assert_eq!(f.len(), 2);
    let (a, b) = (&f[0], &f[1]);
    let rho = Material::granite().density;
    assert!((a.volume - t.volume).abs() < 1e-12 * t.volume);
    assert!((b.volume - 8.0 * t.volume).abs() < 1e-9 * b.volume);
    assert!((b.mass - rho * 8.0 * t.volume).abs() < 1e-9 * b.mass);
    // Principal extents do not care about the rotation and scale with the size.
    for k in 0..3 {
        assert!(
            (b.extents[k] - 2.0 * a.extents[k]).abs() < 1e-9 * b.extents[k],
            "{k}: {:?} vs {:?}",
            b.extents,
            a.extents
        );
    }
    assert!((b.centroid - V3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
    // Both copies have the same bond topology.
    assert_eq!(e.bonds.face_count(), 2 * t.bonds.len());
}
