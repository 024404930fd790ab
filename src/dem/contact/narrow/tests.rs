//! Tests of the narrow phase: analytic overlaps, the placed path against the world copy,
//! and the shortcuts (early gap exit, witness, skipped planes) against the full answers.

use super::*;

fn cube(center: V3, half: f64) -> WorldPoly {
    let s = Shape::new(Polyhedron::cuboid(-V3::repeat(half), V3::repeat(half), 0));
    WorldPoly::new(&s, &center, &M3::identity(), 1.0)
}

#[test]
fn overlapping_cubes_give_slab_volume_and_face_normal() {
    let a = cube(V3::zeros(), 0.5);
    // A smaller cube pressed into a's +x face: overlap slab 0.05 × 0.6 × 0.6.
    let b = cube(V3::new(0.75, 0.1, 0.0), 0.3);
    let g = poly_poly(&a, &b).unwrap();
    assert!((g.volume - 0.018).abs() < 1e-12);
    assert!((g.normal - V3::x()).norm() < 1e-12);
    assert!((g.area - 0.36).abs() < 1e-12);
    assert!((g.point - V3::new(0.475, 0.1, 0.0)).norm() < 1e-12);
    assert!(poly_poly(&a, &cube(V3::new(1.01, 0.0, 0.0), 0.5)).is_none());
}

#[test]
fn separating_axis_is_found_for_apart_cubes_and_not_for_touching() {
    let s = Shape::new(Polyhedron::cuboid(-V3::repeat(0.5), V3::repeat(0.5), 0));
    let r = nalgebra::Rotation3::from_euler_angles(0.0, 0.0, 0.7).into_inner();
    let a = Placed {
        shape: &s,
        pos: V3::zeros(),
        rot: M3::identity(),
        scale: 1.0,
    };
    let far = Placed {
        shape: &s,
        pos: V3::new(1.3, 0.4, 0.0),
        rot: r,
        scale: 1.0,
    };
    let (axis, gap) = separating_axis(&a, &far, None).unwrap();
    assert!(gap > 0.0);
    assert!(poly_poly(
        &WorldPoly::new(&s, &a.pos, &a.rot, 1.0),
        &WorldPoly::new(&s, &far.pos, &r, 1.0)
    )
    .is_none());
    // The found axis works again as a hint.
    assert_eq!(separating_axis(&a, &far, Some(axis)), Some((axis, gap)));
    // Along x, the gap to a unit cube 1.3 away turned by 0.7 rad about z is known.
    let (_, gx) = separating_axis(&a, &far, Some(V3::x())).unwrap();
    let half = 0.5 * (0.7f64.cos() + 0.7f64.sin());
    assert!((gx - (1.3 - 0.5 - half)).abs() < 1e-12);
    let near = Placed {
        shape: &s,
        pos: V3::new(0.9, 0.0, 0.0),
        rot: M3::identity(),
        scale: 1.0,
    };
    assert!(separating_axis(&a, &near, None).is_none());
}

#[test]
fn cube_in_floor_gives_depth_and_winkler_energy() {
    let a = cube(V3::new(0.0, 0.0, 0.4), 0.5);
    let g = poly_halfspace(&a, &V3::zeros(), &V3::z()).unwrap();
    assert!((g.volume - 0.1).abs() < 1e-12);
    assert!((g.area - 1.0).abs() < 1e-12);
    // Winkler energy ∫ k_v h dV = k_v · V · depth(centroid) = k_v · 0.1 · 0.05.
    assert!((g.elastic_factor - 0.05).abs() < 1e-12);
}

/// Bit patterns of every field, so that two geometries compare to the bit.
fn bits(g: &Option<ContactGeometry>) -> Option<[u64; 9]> {
    g.map(|g| {
        [
            g.normal.x,
            g.normal.y,
            g.normal.z,
            g.point.x,
            g.point.y,
            g.point.z,
            g.volume,
            g.area,
            g.elastic_factor,
        ]
        .map(f64::to_bits)
    })
}

#[test]
fn placed_cells_give_their_world_copies_geometry_and_full_scans_gaps_to_the_bit() {
    // Random convex cells (hulls of 12 to 30 points, a seeded stream) in random poses,
    // many of them overlapping; larger and smaller cells alternate, so the thread's
    // buffers are reused after holding more than the next pair needs.
    let mut uniform = uniform_stream(0x2545_f491_4f6c_dd1d);
    let shapes = random_shapes(&mut uniform);
    let (mut pairs, mut walls, mut apart) = (0, 0, 0);
    for t in 0..400 {
        let a = random_pose(&shapes[t % 8], t, &mut uniform);
        let b = random_pose(&shapes[(t * 3 + 1) % 8], t, &mut uniform);
        // The gap along an axis, its scan cut short, is the full scan's: b moved off
        // along the axis, so that about half the axes separate.
        let (off, d) = moved_off(b, 1.0, &mut uniform);
        let ((alo, ahi), (blo, bhi)) = (a.extent(&d), off.extent(&d));
        let full = (blo - ahi).max(alo - bhi);
        let want = (full > 0.0).then_some(full.to_bits());
        assert_eq!(a.gap_along(&off, &d).map(f64::to_bits), want, "axis {t}");
        apart += usize::from(want.is_some());
        let world = |p: &Placed| WorldPoly::new(p.shape, &p.pos, &p.rot, p.scale);
        let want = poly_poly(&world(&a), &world(&b));
        assert_eq!(bits(&poly_poly_placed(&a, &b)), bits(&want), "pair {t}");
        pairs += usize::from(want.is_some());
        let n = V3::new(uniform(), uniform(), uniform()).normalize();
        let p = a.pos + 0.3 * n;
        let want = poly_halfspace(&world(&a), &p, &n);
        assert_eq!(
            bits(&poly_halfspace_placed(&a, &p, &n)),
            bits(&want),
            "wall {t}"
        );
        walls += usize::from(want.is_some());
    }
    // Enough of them touch for the comparison to mean something.
    assert!(
        pairs > 100 && walls > 300,
        "{pairs} pairs and {walls} walls touched"
    );
    assert!(apart > 50 && apart < 350, "{apart} of 400 axes separate");
}

/// A seeded stream of numbers uniform on [−0.5, 0.5) (xorshift).
fn uniform_stream(mut state: u64) -> impl FnMut() -> f64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// Eight random convex cells: hulls of 12 to 30 points.
fn random_shapes(uniform: &mut impl FnMut() -> f64) -> Vec<Shape> {
    (0..8)
        .map(|k| {
            let pts: Vec<V3> = (0..12 + 6 * (k % 4))
                .map(|_| V3::new(uniform(), uniform(), uniform()))
                .collect();
            Shape::new(crate::geom::hull::convex_hull(&pts).unwrap())
        })
        .collect()
}

/// `shape` in a random pose near (t, t, t), scaled by 0.5 to 1.5.
fn random_pose<'a>(shape: &'a Shape, t: usize, uniform: &mut impl FnMut() -> f64) -> Placed<'a> {
    Placed {
        shape,
        pos: V3::new(uniform(), uniform(), uniform()) * 0.8 + V3::repeat(t as f64),
        rot: nalgebra::Rotation3::from_euler_angles(
            6.0 * uniform(),
            6.0 * uniform(),
            6.0 * uniform(),
        )
        .into_inner(),
        scale: 1.0 + uniform(),
    }
}

/// `p` moved by `least` to `least` + 1 along a random direction, and that direction.
fn moved_off<'a>(p: Placed<'a>, least: f64, uniform: &mut impl FnMut() -> f64) -> (Placed<'a>, V3) {
    let d = V3::new(uniform(), uniform(), uniform()).normalize();
    let pos = p.pos + (least + uniform()) * d;
    (Placed { pos, ..p }, d)
}

#[test]
fn a_witness_inside_both_cells_by_the_margin_proves_overlap() {
    // Unit cubes 0.9 apart along x overlap in the slab 0.4 ≤ x ≤ 0.5.
    let s = Shape::new(Polyhedron::cuboid(-V3::repeat(0.5), V3::repeat(0.5), 0));
    let at = |x: f64| Placed {
        shape: &s,
        pos: V3::new(x, 0.0, 0.0),
        rot: M3::identity(),
        scale: 1.0,
    };
    let (a, b) = (at(0.0), at(0.9));
    let margin = shortcut_margin(2.0 * s.radius, 0.9);
    let witnessed = |x: f64| overlap_witnessed(&a, &b, &V3::new(x, 0.1, -0.2));
    assert!(witnessed(0.45));
    assert!(witnessed(0.4 + 2.0 * margin) && witnessed(0.5 - 2.0 * margin));
    assert!(!witnessed(0.4 + 0.5 * margin) && !witnessed(0.5 - 0.5 * margin));
    assert!(!witnessed(0.3) && !witnessed(0.6));
    // Touching cubes share no ball, whatever the point.
    assert!(!overlap_witnessed(&a, &at(1.0), &V3::new(0.5, 0.0, 0.0)));
}

#[test]
fn a_witnessed_pair_has_no_separating_axis_and_overlap_centroids_are_witnesses() {
    // Random hull pairs in random poses: wherever a point is accepted as a witness, the
    // full axis scan finds no separation; the overlap's own centroid is accepted for
    // nearly every overlapping pair, and no point is for a pair the scan separates.
    let mut uniform = uniform_stream(0x9e37_79b9_7f4a_7c15);
    let shapes = random_shapes(&mut uniform);
    let (mut overlapping, mut centroids, mut separated, mut accepted) = (0, 0, 0, 0);
    for t in 0..400 {
        let a = random_pose(&shapes[t % 8], t, &mut uniform);
        let b = random_pose(&shapes[(t * 5 + 3) % 8], t, &mut uniform);
        // Moved off along a random direction, so that a fair share come apart.
        let (b, _) = moved_off(b, 0.5, &mut uniform);
        let scan = separating_axis(&a, &b, None);
        separated += usize::from(scan.is_some());
        let centroid = poly_poly_placed(&a, &b).map(|g| g.point);
        if let Some(p) = centroid {
            overlapping += 1;
            centroids += usize::from(overlap_witnessed(&a, &b, &p));
        }
        let others = [a.pos, b.pos, (a.pos + b.pos) / 2.0];
        for p in centroid.iter().chain(&others) {
            if overlap_witnessed(&a, &b, p) {
                accepted += 1;
                assert!(
                    scan.is_none(),
                    "pair {t}: witness {p:?} of a separated pair"
                );
            }
        }
    }
    assert!(
        overlapping > 100 && separated > 100,
        "{overlapping} overlap, {separated} apart"
    );
    assert!(
        centroids * 20 >= overlapping * 19,
        "{centroids} of {overlapping} centroids"
    );
    assert!(accepted > centroids, "{accepted} points accepted");
}

#[test]
fn planes_clear_of_the_bounding_ball_leave_the_overlap_to_the_bit() {
    // A cube of half-width 0.5 has bounding radius √3/2 ≈ 0.866 about its centre.
    let c = V3::new(2.0, -1.0, 0.5);
    let r = 0.75f64.sqrt();
    assert!(!may_cut(&V3::x(), c.x + 0.87, &c, r));
    assert!(may_cut(&V3::x(), c.x + 0.86, &c, r) && may_cut(&V3::x(), c.x + 0.5, &c, r));
    assert!(may_cut(&-V3::x(), -c.x + 0.5, &c, r));
    // On random hull pairs the overlap clipped by the planes that may cut is the overlap
    // clipped by all of b's planes, while a fair share of the planes are skipped.
    let mut uniform = uniform_stream(0x6a09_e667_f3bc_c908);
    let shapes = random_shapes(&mut uniform);
    let (mut touching, mut planes, mut skipped) = (0, 0, 0);
    for t in 0..400 {
        let a = random_pose(&shapes[t % 8], t, &mut uniform);
        let b = random_pose(&shapes[(t * 7 + 2) % 8], t, &mut uniform);
        let (wa, wb) = (
            WorldPoly::new(a.shape, &a.pos, &a.rot, a.scale),
            WorldPoly::new(b.shape, &b.pos, &b.rot, b.scale),
        );
        let all = wb.poly.planes(TAG_B);
        let full = overlap_geometry(
            &FlatPoly::from(&wa.poly),
            &wb.poly.vertices,
            &all,
            || all.clone(),
            &(b.pos - a.pos),
            &mut Default::default(),
            &mut CutScratch::default(),
        );
        assert_eq!(bits(&poly_poly_placed(&a, &b)), bits(&full), "pair {t}");
        if full.is_some() {
            touching += 1;
            planes += all.len();
            skipped += all
                .iter()
                .filter(|p| !may_cut(&p.normal, p.offset, &a.pos, a.radius()))
                .count();
        }
    }
    assert!(touching > 100, "{touching} pairs touch");
    assert!(
        skipped * 10 > planes,
        "{skipped} of {planes} planes skipped"
    );
}

#[test]
fn placed_turned_cubes_give_the_slab() {
    let big = Shape::new(Polyhedron::cuboid(-V3::repeat(0.5), V3::repeat(0.5), 0));
    let small = Shape::new(Polyhedron::cuboid(-V3::repeat(0.3), V3::repeat(0.3), 0));
    let rot = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.0).into_inner();
    let at = V3::new(-2.0, 5.0, 1.0);
    let a = Placed {
        shape: &big,
        pos: at,
        rot,
        scale: 1.0,
    };
    // The small cube pressed 0.05 into a's +x face, in a's frame: the slab of the test
    // above, turned and moved.
    let b = Placed {
        shape: &small,
        pos: at + rot * V3::new(0.75, 0.1, 0.0),
        rot,
        scale: 1.0,
    };
    let g = poly_poly_placed(&a, &b).unwrap();
    assert!((g.volume - 0.018).abs() < 1e-12);
    assert!((g.normal - rot * V3::x()).norm() < 1e-12);
    assert!((g.area - 0.36).abs() < 1e-12);
    assert!((g.point - (at + rot * V3::new(0.475, 0.1, 0.0))).norm() < 1e-12);
}

/// A cube of half-size `half` turned by `rot` about its centre `center`.
fn turned_cube(center: V3, half: f64, rot: &M3) -> WorldPoly {
    let s = Shape::new(Polyhedron::cuboid(-V3::repeat(half), V3::repeat(half), 0));
    WorldPoly::new(&s, &center, rot, 1.0)
}

#[test]
fn a_cube_inside_another_meets_its_nearest_face_as_a_winkler_wall() {
    // A 0.2 cube wholly inside a unit cube, its centre 0.2 below the top face and farther
    // from every other: the Winkler energy against that face is k_v V h_c, h_c = 0.2.
    let rot = nalgebra::Rotation3::from_euler_angles(0.3, 0.5, 0.2).into_inner();
    let small = turned_cube(V3::new(0.05, -0.1, 0.3), 0.1, &rot);
    let big = cube(V3::zeros(), 0.5);
    let g = poly_poly(&small, &big).expect("a cell inside another is in contact");
    assert!(g.nested);
    assert!((g.volume - 0.008).abs() < 1e-12);
    assert!((g.elastic_factor - 0.2).abs() < 1e-12);
    // The force k_v V on the small cube (−normal) points out through the top face.
    assert!((g.normal + V3::z()).norm() < 1e-12);
    assert!((g.area - 0.008 / 0.4).abs() < 1e-12);
    // The other way round: the same energy, the normal from the big cube to the small one.
    let h = poly_poly(&big, &small).unwrap();
    assert!((h.elastic_factor - 0.2).abs() < 1e-12);
    assert!((h.normal - V3::z()).norm() < 1e-12);
}

#[test]
fn a_turned_cube_sinking_through_a_face_stores_energy_bounded_and_continuous() {
    // A 0.2 cube, turned (three ways) so that its last corner leaves the top face of a unit
    // cube alone, is moved down through that face in steps of 0.1 mm until it is wholly
    // inside. The force is k_v V (k_v = 1 here), so between two positions dz apart a
    // Winkler wall's energy changes by V dz (0.5 V/A, exact for a slab, runs up to 1.5 ×
    // faster for the pyramids and frusta of a turned cube; 2 × is allowed); it never exceeds
    // the Winkler energy of the whole cube at its deepest point, V times the depth of its
    // lowest vertex. Without the nested geometry the Winkler depth 0.5 V/A grows without
    // bound as the crossing area A closes.
    for (roll, pitch, yaw) in [(0.4, 0.7, 0.1), (0.9, 0.2, 0.5), (0.1, 0.3, 1.2)] {
        let rot = nalgebra::Rotation3::from_euler_angles(roll, pitch, yaw).into_inner();
        sink_through_the_top_face(&rot);
    }
}

/// The sinking of [`a_turned_cube_sinking_through_a_face_stores_energy_bounded_and_continuous`]
/// for one turn `rot` of the small cube.
fn sink_through_the_top_face(rot: &M3) {
    let big = cube(V3::zeros(), 0.5);
    let reach = (0..8)
        .map(|k| {
            let c = V3::new(
                if k & 1 == 0 { -0.1 } else { 0.1 },
                if k & 2 == 0 { -0.1 } else { 0.1 },
                if k & 4 == 0 { -0.1 } else { 0.1 },
            );
            (rot * c).z
        })
        .fold(0.0, f64::max);
    let dz = 1e-4;
    let (mut last, mut nested, mut plain) = (None::<(f64, f64)>, 0, 0);
    let mut z = 0.5 + reach - dz;
    while z > 0.5 - reach - 0.02 {
        let small = turned_cube(V3::new(0.1, 0.0, z), 0.1, rot);
        let g = poly_poly(&small, &big).expect("touching");
        let energy = g.volume * g.elastic_factor;
        let lowest = 0.5 - (z - reach);
        assert!(
            energy.is_finite() && energy <= g.volume * lowest + 1e-15,
            "z {z}"
        );
        assert!(g.normal.z < 0.0, "z {z}: the small cube is pushed up");
        if let Some((e0, v0)) = last {
            assert!(
                (energy - e0).abs() <= 2.0 * v0.max(g.volume) * dz + 1e-15,
                "z {z}: energy {e0} → {energy}"
            );
        }
        nested += usize::from(g.nested);
        plain += usize::from(!g.nested);
        last = Some((energy, g.volume));
        z -= dz;
    }
    assert!(nested > 10 && plain > 10, "{nested} nested, {plain} plain");
    // Wholly inside, the energy is the Winkler wall's: V times the centroid's depth.
    let (e, _) = last.unwrap();
    assert!((e - 0.008 * (0.5 - (z + dz))).abs() < 1e-12);
}
