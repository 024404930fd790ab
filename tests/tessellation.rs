//! Voronoi tessellation of rock hulls: exact volume conservation, shared-face consistency and
//! the template's bond geometry.

use conecrusher::geom::{mass_properties, V3};
use conecrusher::rng::Rng;
use conecrusher::rock::voronoi::tessellate;
use conecrusher::rock::{generate_hull, HullSpec, RockTemplate, Seeding};

#[test]
fn tessellation_conserves_the_hull_volume() {
    for (cells, seed, seeding) in [
        (10, 1, Seeding::Random { lloyd: 0 }),
        (200, 2, Seeding::PoissonDisk { lloyd: 2 }),
        (800, 3, Seeding::Random { lloyd: 1 }),
    ] {
        let mut rng = Rng::new(seed);
        let hull = generate_hull(&HullSpec::irregular(0.1), &mut rng).unwrap();
        let t = RockTemplate::build(&hull, cells, seeding, &mut rng).unwrap();
        assert_eq!(t.cells.len(), cells);
        let sum: f64 = t.cells.iter().map(|c| c.volume).sum();
        let hv = mass_properties(&hull).volume;
        assert!(
            ((sum - hv) / hv).abs() < 1e-9,
            "{cells} cells: {sum} vs {hv}"
        );
        assert!(t.volume_error_rel < 1e-9);
        // Each cell's shape sits in its principal frame: centroid at the origin, diagonal
        // inertia.
        for c in &t.cells {
            let mp = mass_properties(&c.shape);
            assert!(mp.centroid.norm() < 1e-9 * 0.1);
            let off =
                mp.inertia[(0, 1)].abs() + mp.inertia[(0, 2)].abs() + mp.inertia[(1, 2)].abs();
            assert!(off < 1e-9 * mp.inertia.trace());
        }
    }
}

#[test]
fn shared_faces_match_from_both_sides_and_tile_the_interior() {
    let mut rng = Rng::new(9);
    let hull = generate_hull(
        &HullSpec::Box {
            size: V3::new(0.02, 0.03, 0.04),
        },
        &mut rng,
    )
    .unwrap();
    let seeds = conecrusher::rock::seeds::random_inside(&hull, 60, &mut rng);
    let cells = tessellate(&hull, &seeds).unwrap();
    // Face i→j has the same area as face j→i, and their normals are opposite.
    for (i, c) in cells.iter().enumerate() {
        for f in c.faces.iter().filter(|f| f.tag >= 0) {
            let j = f.tag as usize;
            let g = cells[j]
                .faces
                .iter()
                .find(|g| g.tag == i as i64)
                .expect("neighbour face");
            let (a, b) = (c.face_area(f), cells[j].face_area(g));
            assert!((a - b).abs() < 1e-9 * a.max(1e-12) + 1e-15);
            assert!((f.normal + g.normal).norm() < 1e-9);
        }
    }
    // Interior + hull faces account for the whole surface: Σ hull-face areas = hull area.
    let hull_area: f64 = cells
        .iter()
        .flat_map(|c| {
            c.faces
                .iter()
                .filter(|f| f.tag < 0)
                .map(move |f| c.face_area(f))
        })
        .sum();
    assert!((hull_area - hull.surface_area()).abs() < 1e-9 * hull_area);
}

#[test]
fn template_bonds_carry_face_geometry() {
    let mut rng = Rng::new(4);
    let hull = generate_hull(&HullSpec::irregular(0.05), &mut rng).unwrap();
    let t = RockTemplate::build(&hull, 50, Seeding::default(), &mut rng).unwrap();
    for b in &t.bonds {
        let (ci, cj) = (&t.cells[b.i], &t.cells[b.j]);
        for n in &b.nodes {
            // Both anchors name the same point of the rock frame.
            let pi = ci.position + ci.orientation * n.anchor_i;
            let pj = cj.position + cj.orientation * n.anchor_j;
            assert!((pi - pj).norm() < 1e-12);
        }
        // The two outward normals are opposite in the rock frame (eq. 6's n_i, n_j).
        let ni = ci.orientation * b.normal_i;
        let nj = cj.orientation * b.normal_j;
        assert!((ni + nj).norm() < 1e-9);
        assert!(b.l_i > 0.0 && b.l_j > 0.0 && b.area > 0.0 && b.nodes.len() >= 3);
    }
}

#[test]
fn rocks_from_point_cloud_and_mesh_files() {
    let dir = std::env::temp_dir().join(format!("cc_shapes_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let obj = dir.join("rock.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 10 0 0\nv 0 10 0\nv 0 0 10\nv 10 10 10\nf 1 2 3\n",
    )
    .unwrap();
    let mut rng = Rng::new(1);
    let h = generate_hull(
        &HullSpec::File {
            path: obj,
            unit_scale: 1e-3,
        },
        &mut rng,
    )
    .unwrap();
    let v = mass_properties(&h).volume;
    assert!(v > 0.0 && v < 1e-6);
    let bad = dir.join("flat.xyz");
    std::fs::write(&bad, "0 0 0\n1 0 0\n0 1 0\n1 1 0\n").unwrap();
    assert!(generate_hull(
        &HullSpec::File {
            path: bad,
            unit_scale: 1.0
        },
        &mut rng
    )
    .is_err());
    assert!(generate_hull(
        &HullSpec::File {
            path: dir.join("missing.stl"),
            unit_scale: 1.0
        },
        &mut rng
    )
    .is_err());
}

#[test]
fn lever_ratio_matches_tessellated_cells() {
    // The contact law uses l = LEVER_RATIO × r_eq for a cell's centroid-to-face distance; it
    // must match what relaxed Voronoi cells actually have.
    for (cells, seed) in [(50, 1), (200, 2), (800, 3)] {
        let mut rng = Rng::new(seed);
        let hull = generate_hull(&HullSpec::irregular(0.1), &mut rng).unwrap();
        let t = RockTemplate::build(&hull, cells, Seeding::default(), &mut rng).unwrap();
        let r = |k: usize| (3.0 * t.cells[k].volume / (4.0 * std::f64::consts::PI)).cbrt();
        let mean = t
            .bonds
            .iter()
            .map(|b| (b.l_i + b.l_j) / (r(b.i) + r(b.j)))
            .sum::<f64>()
            / t.bonds.len() as f64;
        eprintln!("{cells} cells: mean (l_i + l_j)/(r_i + r_j) = {mean:.4}");
        assert!(
            (mean - conecrusher::dem::contact::LEVER_RATIO).abs() < 0.03,
            "{cells}: {mean}"
        );
    }
}

#[test]
fn surface_lever_is_the_surface_cells_radius() {
    use conecrusher::geom::Polyhedron;
    use std::f64::consts::PI;
    // A 2 × 2 × 2 cube tessellated from its octant centres: eight unit cubes, each with
    // three faces on the hull, so the lever is the unit cube's volume-equivalent radius.
    let cube = Polyhedron::cuboid(V3::new(-1.0, -1.0, -1.0), V3::new(1.0, 1.0, 1.0), -1);
    let mut seeds = Vec::new();
    for x in [-0.5, 0.5] {
        for y in [-0.5, 0.5] {
            for z in [-0.5, 0.5] {
                seeds.push(V3::new(x, y, z));
            }
        }
    }
    let cells = tessellate(&cube, &seeds).unwrap();
    let t = RockTemplate::from_cells(cube.clone(), 8.0, cells).unwrap();
    let unit = (3.0 / (4.0 * PI)).cbrt();
    assert!((t.surface_lever() - unit).abs() < 1e-12 * unit);
    // Two unequal slabs, x < 0.5 (volume 6) and x > 0.5 (volume 2): hull areas 16 and 8, so
    // Σ A / Σ (A / r) with r = (3 V / 4π)^(1/3).
    let two = tessellate(&cube, &[V3::new(0.0, 0.0, 0.0), V3::new(1.0, 0.0, 0.0)]).unwrap();
    let t = RockTemplate::from_cells(cube.clone(), 8.0, two).unwrap();
    let r = |v: f64| (3.0 * v / (4.0 * PI)).cbrt();
    let want = 24.0 / (16.0 / r(6.0) + 8.0 / r(2.0));
    assert!(
        (t.surface_lever() - want).abs() < 1e-12 * want,
        "{} against {want}",
        t.surface_lever()
    );
    // One cell: the hull's own radius.
    let one = RockTemplate::from_cells(cube.clone(), 8.0, vec![cube]).unwrap();
    assert!((one.surface_lever() - r(8.0)).abs() < 1e-12 * r(8.0));
}
