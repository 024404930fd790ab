//! The crusher scene on the lab machine: the CSS the mantle is set to is the gap measured
//! over a revolution, mass is conserved, an empty machine draws no power and sits at the
//! shaft's weight, a closer setting gives a finer product, double feed gives double
//! throughput, runs repeat exactly (a copy of the crusher steps on bit for bit), cells crumble
//! where the crushing stress is carried, and bad settings are refused with a message. The
//! command line's tests are in `crusher_cli.rs`.

use conecrusher::crusher::{Crusher, Machine, Scene};
use conecrusher::geom::V3;

/// Smallest distance from the mantle surface to the concave, sampled over one revolution:
/// mantle points (profile × azimuth) placed by the gyrating wall's own pose at each phase,
/// measured by the concave wall's distance function.
fn measured_gap(m: &Machine, h: f64) -> f64 {
    let concave = m.concave_wall();
    let mut best = f64::INFINITY;
    for k in 0..24 {
        let phase = 2.0 * std::f64::consts::PI * k as f64 / 24.0;
        let mantle = m.mantle_wall(h, phase, 0.0, 0.0);
        for w in m.mantle.points.windows(2) {
            for s in 0..=200 {
                let t = s as f64 / 200.0;
                let (r, z) = (
                    w[0][0] + t * (w[1][0] - w[0][0]),
                    w[0][1] + t * (w[1][1] - w[0][1]),
                );
                for a in 0..720 {
                    let az = 2.0 * std::f64::consts::PI * a as f64 / 720.0;
                    let local = V3::new(r * az.cos(), r * az.sin(), z);
                    let x = mantle.rotation * local + mantle.origin;
                    best = best.min(concave.distance(&x));
                }
            }
        }
    }
    best
}

#[test]
fn css_set_is_the_smallest_gap_over_a_revolution() {
    let s = Scene::lab();
    let m = Machine::from_spec(&s.machine).unwrap();
    for css_mm in [5.0, 7.0, 10.0] {
        let h = m.offset_for_css(css_mm * 1e-3).unwrap();
        let g = measured_gap(&m, h) * 1e3;
        assert!(
            (g - css_mm).abs() < 0.02 * css_mm,
            "CSS {css_mm} mm: measured gap {g:.4} mm"
        );
        // OSS = CSS + throw (the stroke is horizontal; the gap is measured normal to the
        // wall, so it comes out a little less than the full throw on a sloping wall).
        let oss = m.oss(h) * 1e3;
        assert!(
            oss > css_mm + 0.8 * s.machine.throw_mm && oss < css_mm + 1.05 * s.machine.throw_mm
        );
    }
}

#[test]
fn ch660_scene_reads_and_reaches_its_css() {
    let s = Scene::from_json(conecrusher::crusher::scene::CH660_SCENE, None).unwrap();
    let m = Machine::from_spec(&s.machine).unwrap();
    let h = m.offset_for_css(s.css_mm * 1e-3).unwrap();
    // The tolerance for the full-size machine: 0.5 mm.
    let g = measured_gap(&m, h) * 1e3;
    assert!(
        (g - s.css_mm).abs() < 0.5,
        "CSS {} mm: measured gap {g:.3} mm",
        s.css_mm
    );
}

fn short_run(mut s: Scene, t: f64) -> Crusher {
    s.output.snapshot_interval_s = 0.0;
    let mut c = Crusher::new(s).unwrap();
    c.advance_to(t).unwrap();
    c
}

/// The crusher's engine is prepared empty (its time step from the probe rocks); once a rock is
/// in, its critical time step is known and above the step (the energy guard's messages quote it).
#[test]
fn the_critical_time_step_is_known_once_rocks_are_in() {
    let c = short_run(Scene::lab(), 0.2);
    assert!(!c.engine.bodies.is_empty(), "a rock was fed by 0.2 s");
    let (crit, _, _) = c.engine.critical_time_step();
    assert!(
        c.engine.dt_crit().is_finite(),
        "dt_crit {}",
        c.engine.dt_crit()
    );
    assert!(
        c.engine.dt() < c.engine.dt_crit(),
        "dt {} dt_crit {}",
        c.engine.dt(),
        c.engine.dt_crit()
    );
    // The same bodies as at the last feed (nothing left yet), so the same estimate.
    assert!(
        (c.engine.dt_crit() - crit).abs() <= 1e-12 * crit,
        "{} vs {crit}",
        c.engine.dt_crit()
    );
}

#[test]
fn mass_balance_holds_and_runs_repeat_exactly() {
    let a = short_run(Scene::lab(), 0.6);
    let total = a.feeder.fed;
    assert!(
        total > 0.0 && a.product_kg > 0.0,
        "fed {total} kg, product {}",
        a.product_kg
    );
    let err = a.mass_balance_error_kg().abs();
    assert!(err < 1e-12 * total.max(1.0), "mass balance error {err} kg");
    let b = short_run(Scene::lab(), 0.6);
    let (sa, sb) = (a.summary(0.0), b.summary(0.0));
    assert_eq!(sa, sb, "same seed, same scene: identical results");
    let mut other = Scene::lab();
    other.seed = 2;
    let c = short_run(other, 0.6);
    assert_ne!(c.feeder.fed, a.feeder.fed, "another seed draws other rocks");
}

/// The summary's hold-up rise over the averaged revolutions is what the mass balance says
/// stayed in the chamber meanwhile (fed − product − lost, read off the same run where the
/// window opens and where it closes), and the lab chamber, still filling after 1 s, is
/// called unsteady; the empty machine is steady.
#[test]
fn the_summary_says_whether_the_chamber_was_steady() {
    let run = short_run(Scene::lab(), 1.0);
    let s = run.summary(0.0);
    let revs = &run.sensors.revolutions;
    let from = revs.len() - s.revolutions_averaged;
    assert!(from > 0 && s.revolutions_averaged > 1);
    // The same run again, read where the window opens and where it closes (the last whole
    // revolution's end, before the run's): fed, discharged and lost.
    let mut c = short_run(Scene::lab(), revs[from - 1].t_end);
    let read = |c: &Crusher| (c.feeder.fed, c.product_kg, c.lost_kg);
    let (fed0, product0, lost0) = read(&c);
    assert_eq!(c.time(), revs[from - 1].t_end);
    c.advance_to(revs[revs.len() - 1].t_end).unwrap();
    assert_eq!(c.time(), revs[revs.len() - 1].t_end);
    let (fed1, product1, lost1) = read(&c);
    let stayed = (fed1 - fed0) - (product1 - product0) - (lost1 - lost0);
    assert!(
        (s.holdup_rise_kg - stayed).abs() < 1e-12,
        "rise {} kg, the balance says {stayed} kg",
        s.holdup_rise_kg
    );
    let left = product1 - product0;
    assert!(
        s.holdup_rise_kg > 0.1 * (left + s.holdup_rise_kg),
        "the lab chamber is still filling at 1 s: rise {} kg, left {left} kg",
        s.holdup_rise_kg
    );
    assert!(!s.steady);
    let mut idle = Scene::lab();
    idle.feed.rate_tph = 0.0;
    let e = short_run(idle, 0.3).summary(0.0);
    assert!(e.steady && e.holdup_rise_kg == 0.0, "{e:?}");
}

/// `--average-from`: a summary over the revolutions that begin at or after a time averages
/// those. Its power, pressure and crushing force are the plain means of their rows (the
/// revolutions are equally long, to a step), its throughput is their product over their
/// time, its hold-up rise is the hold-up between the window's ends, its P80 lies between the
/// sieves its PSD passes 0.8 at, and a window opened where the last half begins is the
/// default summary.
#[test]
fn a_summary_averages_the_revolutions_from_the_time_asked() {
    use conecrusher::crusher::report::Window;
    let run = short_run(Scene::lab(), 0.75);
    let revs = &run.sensors.revolutions;
    assert_eq!(revs.len(), 7);
    let half = run.summary(0.0);
    assert_eq!(half.revolutions_averaged, 4);
    let k = revs.len() - half.revolutions_averaged;
    assert_eq!(half.averaged_from_s, revs[k].t_start);
    assert_eq!(run.summary_over(0.0, Window::From(revs[k].t_start)), half);
    // Revolutions 4, 5 and 6 begin at or after 0.35 s (at 0.4, 0.5 and 0.6 s).
    let s = run.summary_over(0.0, Window::From(0.35));
    let w = &revs[4..];
    assert_eq!(
        (s.revolutions_averaged, s.averaged_from_s),
        (3, w[0].t_start)
    );
    let mean = |f: fn(&conecrusher::crusher::sensors::Revolution) -> f64| {
        w.iter().map(f).sum::<f64>() / w.len() as f64
    };
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-4 * b.abs().max(1e-12);
    assert!(close(s.power_kw, mean(|r| r.power_w) / 1e3), "{s:?}");
    assert!(close(s.pressure_mpa, mean(|r| r.pressure_pa) / 1e6));
    assert!(close(
        s.crushing_force_kn,
        mean(|r| r.crushing_force_n) / 1e3
    ));
    let left: f64 = w.iter().map(|r| r.product_kg).sum();
    let span = w[2].t_end - w[0].t_start;
    assert!(left > 0.0, "no product in the window");
    // kg/s to t/h: × 3600 s/h / 1000 kg/t.
    assert!(close(s.throughput_tph, left / span * 3.6), "{s:?}");
    assert_eq!(s.holdup_rise_kg, w[2].holdup_kg - revs[3].holdup_kg);
    let p = &s.psd;
    let i = p.passing.iter().position(|&x| x >= 0.8).unwrap();
    assert!(i > 0 && p.sieves_mm[i - 1] <= s.p80_mm && s.p80_mm <= p.sieves_mm[i]);
    // A window that opens after the last revolution began averages that one.
    assert_eq!(
        run.summary_over(0.0, Window::From(5.0))
            .revolutions_averaged,
        1
    );
}

#[test]
fn empty_machine_draws_no_power_and_sits_at_the_shaft_weight() {
    let mut s = Scene::lab();
    s.feed.rate_tph = 0.0;
    let c = short_run(s.clone(), 0.25);
    let o = c.outputs();
    assert_eq!(c.sensors.revolutions.len(), 2);
    assert_eq!(o.throughput_tph, 0.0);
    assert_eq!(o.power_kw, 0.0);
    assert_eq!(c.feeder.fed, 0.0);
    // Only the idle (no-load) power of the drive remains at the motor.
    assert_eq!(c.summary(0.0).motor_power_kw, s.machine.no_load_power_kw);
    let p = bare_shaft_pressure_mpa(&s);
    assert!(
        (o.pressure_mpa - p).abs() < 1e-12 * p,
        "{} vs {p}",
        o.pressure_mpa
    );
    // No step rises above it, and the relief (0.15 MPa) never opens.
    let summary = c.summary(0.0);
    assert!((summary.pressure_peak_mpa - p).abs() < 1e-12 * p);
    assert_eq!((summary.relief_s, summary.relief_events), (0.0, 0));
    // The chart is a real PNG of the stated size.
    let dir = std::env::temp_dir().join(format!("conecrusher-chart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("responses.png");
    conecrusher::crusher::chart::write_chart(
        &c,
        conecrusher::crusher::report::Window::LastHalf,
        &png,
    )
    .unwrap();
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let dim = |k: usize| u32::from_be_bytes([bytes[k], bytes[k + 1], bytes[k + 2], bytes[k + 3]]);
    assert_eq!((dim(16), dim(20)), (1500, 900));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Hydrostatic pressure of the bare shaft, m g / (π d² / 4), MPa, from the scene's numbers.
fn bare_shaft_pressure_mpa(s: &Scene) -> f64 {
    let d = s.machine.piston_diameter_mm * 1e-3;
    s.machine.shaft_mass_kg * 9.81 / (std::f64::consts::PI * d * d / 4.0) / 1e6
}

/// A relief pressure below the bare shaft's own opens the relief from the first step: the
/// mantle gives way at the relief rate R to the end of its travel, in (h₀ + travel) / R, and
/// then chatters there, one step down at R for every R / S steps back up at the setting rate
/// S, so it spends S / (R + S) of the rest of the run in relief and enters it once a cycle.
/// The summary's time in relief is checked against that within one cycle (R / S + 1 steps),
/// and its count of entries within two: the count is of entries, so chatter counts each.
#[test]
fn below_the_shaft_pressure_the_relief_opens_to_the_end_of_travel_and_chatters_there() {
    let mut s = Scene::lab();
    s.feed.rate_tph = 0.0;
    s.machine.relief_pressure_mpa = 0.01;
    let run_s = 0.25;
    let c = short_run(s.clone(), run_s);
    let (r, v) = (
        s.machine.relief_rate_mm_s * 1e-3,
        s.machine.setting_rate_mm_s * 1e-3,
    );
    let travel = s.machine.mantle_travel_mm * 1e-3;
    let h0 = c.machine.offset_for_css(s.css_mm * 1e-3).unwrap();
    let dt = c.engine.dt();
    let t_open = (h0 + travel) / r;
    let cycle = (1.0 + r / v) * dt;
    let expected = t_open + (run_s - t_open) * v / (r + v);
    let summary = c.summary(0.0);
    assert!(
        (summary.relief_s - expected).abs() < cycle,
        "in relief {} s, expected {expected} s (a cycle {cycle} s)",
        summary.relief_s
    );
    let cycles = (run_s - t_open) / cycle;
    assert!(
        (summary.relief_events as f64 - (1.0 + cycles)).abs() <= 2.0,
        "{} entries, expected {cycles} cycles and the first",
        summary.relief_events
    );
    // The mantle is at the end of its travel, within one relief step.
    assert!((c.mantle_offset() + travel).abs() <= r * dt * 1.000001);
    // The pressure never rose above the bare shaft's.
    let p = bare_shaft_pressure_mpa(&s);
    assert!((summary.pressure_peak_mpa - p).abs() < 1e-12 * p);
    // The revolutions' rows hold all of it but the open window's, which is at most that
    // window's length.
    let rows: f64 = c.sensors.revolutions.iter().map(|x| x.relief_s).sum();
    let open_s = run_s - c.sensors.revolutions.last().map_or(0.0, |x| x.t_end);
    let rest = summary.relief_s - rows;
    assert!(
        (-1e-15..=open_s + dt).contains(&rest),
        "{rest} s in relief outside the revolutions, whose last ended {open_s} s before the end"
    );
}

#[test]
fn bad_settings_are_refused_with_a_message() {
    let lab = Scene::lab();
    let err = |mut f: Box<dyn FnMut(&mut Scene)>| {
        let mut s = lab.clone();
        f(&mut s);
        match Crusher::new(s) {
            Ok(_) => panic!("accepted"),
            Err(e) => e,
        }
    };
    assert!(err(Box::new(|s| s.css_mm = 0.0)).contains("css_mm"));
    assert!(err(Box::new(|s| s.css_mm = 80.0)).contains("beyond the geometry"));
    assert!(err(Box::new(|s| s.feed.rate_tph = -1.0)).contains("feed.rate_tph"));
    assert!(err(Box::new(|s| s.eccentric_speed_rpm = 0.0)).contains("eccentric speed"));
    assert!(err(Box::new(|s| s.feed.sizes_mm = vec![10.0, 13.0, 40.0])).contains("feed opening"));
    assert!(err(Box::new(|s| s.fidelity.law = "glue".into())).contains("glue"));
    assert!(Scene::from_json("{\"name\": 1}", None).is_err());
    // Inputs changed on a running crusher are checked too, and a bad one changes nothing.
    let mut c = Crusher::new(lab.clone()).unwrap();
    assert!(c.set_css_mm(f64::NAN).is_err());
    assert!(c.set_css_mm(-2.0).is_err());
    assert!(c.set_feed_tph(-0.1).is_err());
    assert!(c.set_speed_rpm(0.0).is_err());
    assert_eq!(c.css_mm(), lab.css_mm);
    assert!(c.set_css_mm(9.0).is_ok());
}

/// Three 1 s runs of the lab machine, side by side on separate threads: (CSS 10 mm, 0.1 t/h),
/// (CSS 10 mm, 0.2 t/h) and (CSS 5 mm, 0.2 t/h).
#[test]
fn smaller_css_gives_finer_product_and_double_feed_double_throughput() {
    let run = |css: f64, tph: f64| {
        let mut s = Scene::lab();
        s.css_mm = css;
        s.feed.rate_tph = tph;
        let c = short_run(s, 1.0);
        assert!(!c.feeder.choked);
        assert!(c.mass_balance_error_kg().abs() < 1e-12);
        c.summary(0.0)
    };
    let (a, b, c) = std::thread::scope(|sc| {
        let a = sc.spawn(|| run(10.0, 0.1));
        let b = sc.spawn(|| run(10.0, 0.2));
        let c = run(5.0, 0.2);
        (a.join().unwrap(), b.join().unwrap(), c)
    });
    let ratio = b.throughput_tph / a.throughput_tph;
    assert!(
        (1.5..=2.5).contains(&ratio),
        "throughput {} → {} t/h, ratio {ratio}",
        a.throughput_tph,
        b.throughput_tph
    );
    assert!(
        c.p80_mm < 0.8 * b.p80_mm,
        "P80 at CSS 5 mm {} vs CSS 10 mm {}",
        c.p80_mm,
        b.p80_mm
    );
    // The closer setting draws more power and pressure from the same feed.
    assert!(c.power_kw > b.power_kw && c.pressure_mpa > b.pressure_mpa);
}

#[test]
fn feed_that_finds_no_room_is_reported_choked_and_keeps_its_mass() {
    use conecrusher::crusher::feed::{Feeder, Library};
    use conecrusher::dem::{Engine, EngineConfig};
    let s = Scene::lab();
    let mut e = Engine::new(s.material().unwrap(), EngineConfig::default()).unwrap();
    let lib = Library::build(&s.fidelity, 1, &mut e).unwrap();
    let rate = 0.1 / 3.6; // kg/s
    let mut f = Feeder::new(&s.feed, rate, e.material.density, s.min_rock_mm() * 1e-3, 1);
    let dt = 1e-3;
    // No room anywhere: nothing is released, what is owed grows at the feed rate, and once
    // a rock has waited longer than the choke time the feed says so.
    let mut t = 0.0;
    // (the first rock falls due after about 0.1 s at this rate)
    while t < s.feed.choke_wait_s + 0.4 {
        t += dt;
        f.feed(&mut e, &lib, t, dt, |_, _, _| false).unwrap();
    }
    assert!(f.choked && f.first_choke.is_some());
    assert_eq!((f.rocks, e.bodies.len()), (0, 0));
    assert!((f.owed - rate * t).abs() < 1e-12);
    // Room again: the backlog is released, the mass fed is exactly the bodies' mass, and the
    // choke clears.
    f.feed(&mut e, &lib, t + dt, dt, |_, _, _| true).unwrap();
    assert!(!f.choked && f.rocks > 0);
    let bodies: f64 = e.bodies.mass.iter().sum();
    assert!((f.fed - bodies).abs() < 1e-15);
    assert!(f.owed < f.fed && f.owed >= 0.0);
}

#[test]
fn a_copy_of_the_crusher_steps_on_bit_identically() {
    let mut a = short_run(Scene::lab(), 0.3);
    assert!(!a.engine.bodies.is_empty() && a.engine.bonds.broken_nodes() > 0);
    let mut b = a.clone();
    a.advance_to(0.45).unwrap();
    b.advance_to(0.45).unwrap();
    assert_eq!(a.summary(0.0), b.summary(0.0));
    assert_eq!(a.engine.bodies.pos, b.engine.bodies.pos);
    assert_eq!(a.engine.energy, b.engine.energy);
    // And the copy is independent: changing its setting leaves the original alone.
    b.set_css_mm(9.0).unwrap();
    assert_eq!(a.css_mm(), 7.0);
}

/// `crumble_stress_mpa`: a cell crumbles where the force through it puts the crushing stress
/// on it. A 10 mm cube held between two plates, each overlapping it by the rule's
/// through-squeeze fraction of its volume, carries F with F / (π r_eq²) = σ_c √s (the softened
/// rock's strength), measured from the contact force on each plate; it crumbles just past
/// that squeeze and not just short of it. The same cube pushed into one plate by 1.5 times
/// that squeeze is not held (nothing on its other side) and does not crumble by stress.
/// Without the option only the scene's `crumble_overlap` stands.
#[test]
fn a_cell_crumbles_where_the_force_through_it_carries_the_crushing_stress() {
    use conecrusher::crusher::discharge::{crumble, Crumbling};
    use conecrusher::dem::shapes::Shape;
    use conecrusher::dem::walls::Wall;
    use conecrusher::dem::{Engine, EngineConfig, Motion};
    use conecrusher::geom::Polyhedron;
    use nalgebra::UnitQuaternion;
    let plain = Crusher::new(Scene::lab()).unwrap();
    assert_eq!(
        plain.crumbling(),
        Crumbling {
            overlap: Scene::lab().fidelity.crumble_overlap,
            stress: None
        }
    );
    let mut s = Scene::lab();
    s.fidelity.crumble_stress_mpa = Some(13.0);
    let rule = Crusher::new(s.clone()).unwrap().crumbling();
    let f = rule.stress.unwrap();
    assert!(f > 0.0 && 1.5 * f < rule.overlap, "{f}");

    let h = 0.005;
    let volume = 8.0 * h * h * h;
    // The cube between a floor and a ceiling 2h apart, shifted so that each overlaps it by
    // `each` of its volume (`floor` alone: only the floor, overlapping by `each`).
    let pinch = |each: f64, floor_only: bool| {
        let cfg = EngineConfig {
            gravity: V3::zeros(),
            dt: Some(1e-8),
            ..EngineConfig::default()
        };
        let mut e = Engine::new(s.material().unwrap(), cfg).unwrap();
        let shape = e.shapes.add(Shape::new(Polyhedron::cuboid(
            -V3::repeat(h),
            V3::repeat(h),
            0,
        )));
        let depth = each * volume / (4.0 * h * h);
        e.add_body(
            shape,
            V3::new(0.0, 0.0, h - depth),
            UnitQuaternion::identity(),
            1.0,
            Motion::Dynamic,
        );
        e.add_wall(Wall::plane("floor", V3::zeros(), V3::z()));
        if !floor_only {
            let top = V3::new(0.0, 0.0, 2.0 * h - 2.0 * depth);
            e.add_wall(Wall::plane("ceiling", top, -V3::z()));
        }
        e.prepare().unwrap();
        e.step().unwrap();
        e
    };
    let e = pinch(f, false);
    let r_eq = (3.0 * volume / (4.0 * std::f64::consts::PI)).cbrt();
    let want = 13.0e6 * s.fidelity.material_scale.sqrt();
    for w in &e.walls {
        let stress = w.force.z.abs() / (std::f64::consts::PI * r_eq * r_eq);
        assert!(
            (stress - want).abs() < 0.01 * want,
            "{}: stress at the crumble squeeze {stress:e} Pa, crushing strength {want:e} Pa",
            w.name
        );
    }
    assert!(
        crumble(&mut pinch(0.99 * f, false), rule, 0.0).is_empty(),
        "crumbled short of the strength"
    );
    assert_eq!(crumble(&mut pinch(1.01 * f, false), rule, 0.0).len(), 1);
    assert!(
        crumble(&mut pinch(1.5 * f, true), rule, 0.0).is_empty(),
        "a cell pushed from one side crumbled by stress"
    );
    // By overlap alone it goes once the plate overlaps it by the scene's fraction.
    let by_overlap = 1.01 * rule.overlap;
    assert_eq!(crumble(&mut pinch(by_overlap, true), rule, 0.0).len(), 1);
}

/// The device loop's batches end where the CPU loop releases the next rock: for a run of
/// rocks, `steps_until_due` (and `accrue` plus one `feed`, as the device loop calls them)
/// releases each one after the same step as calling `feed` after every step, with the same
/// mass owed to the last bit.
#[test]
fn a_batch_ends_at_the_step_the_cpu_loop_releases_the_next_rock() {
    use conecrusher::crusher::feed::{Feeder, Library};
    use conecrusher::dem::{Engine, EngineConfig};
    let s = Scene::lab();
    let mut e = Engine::new(s.material().unwrap(), EngineConfig::default()).unwrap();
    let lib = Library::build(&s.fidelity, 1, &mut e).unwrap();
    let rate = 0.1 / 3.6;
    let dt = 2.67e-6;
    let mut e2 = e.clone();
    let (mut cpu, mut dev) = (
        Feeder::new(&s.feed, rate, e.material.density, s.min_rock_mm() * 1e-3, 1),
        Feeder::new(&s.feed, rate, e.material.density, s.min_rock_mm() * 1e-3, 1),
    );
    // The CPU loop: feed after every step; note the steps at which a rock is released.
    let mut released = Vec::new();
    for k in 1..=200_000u64 {
        let before = cpu.rocks;
        cpu.feed(&mut e, &lib, k as f64 * dt, dt, |_, _, _| true)
            .unwrap();
        if cpu.rocks > before {
            released.push(k);
        }
    }
    assert!(released.len() >= 3, "{released:?}");
    // The device loop: batches of up to 375 steps, cut where a rock falls due.
    let (mut k, mut dev_released) = (0u64, Vec::new());
    while k < 200_000 {
        let n = dev.steps_until_due(&lib, dt, 375.min(200_000 - k));
        let due = dev.due_within(&lib, dt, n);
        k += n;
        let before = dev.rocks;
        dev.accrue(dt, n - 1);
        dev.feed(&mut e2, &lib, k as f64 * dt, dt, |_, _, _| true)
            .unwrap();
        assert_eq!(dev.rocks > before, due, "step {k}");
        if dev.rocks > before {
            dev_released.push(k);
        }
    }
    assert_eq!(released, dev_released);
    assert_eq!(cpu.owed.to_bits(), dev.owed.to_bits());
    assert_eq!(cpu.fed.to_bits(), dev.fed.to_bits());
}
