//! Replicates: runs of one setting that differ only in their random seed, pooled so that a
//! response's standard error covers the random stream and not only the run's own
//! revolutions. A run's own errors ([`crate::stats::weighted_mean`]) say how well that run's
//! mean is known; a run still filling, or one whose few large rocks happen to fall one way,
//! lands further from another seed's run than they say (VALIDATION.md, "Seed scatter"). Two
//! settings run on the same seeds compare pair by pair (common random numbers), which takes
//! out the part of the scatter the pair shares.
//!
//! The approximation: the seeds' runs are independent draws of the setting's response (true
//! of the feed's and the strengths' streams, which the seed alone sets), so the mean's error is
//! s/√n with n − 1 degrees of freedom; with five replicates a 95 % interval is ± 2.78 SE.

use super::accuracy::{Cost, RESPONSES};
use super::report::Summary;
use crate::stats::{paired_difference, replicate_mean};
use serde::Serialize;

/// One response pooled over the replicates, in the unit it names.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PooledResponse {
    /// What it is ("power draw", "fines share", ...).
    pub name: String,
    /// Its unit ("kW", "share of the product", ...).
    pub unit: String,
    /// The mean over the replicates.
    pub mean: f64,
    /// Its standard error over the replicates, s/√n.
    pub se: Option<f64>,
    /// The replicates' sample standard deviation: how far one seed's run falls from another's.
    pub sd: Option<f64>,
    /// The root mean square of the runs' own standard errors (`None` for responses without
    /// them). Were those errors the whole story, `sd` would be about this.
    pub own_se: Option<f64>,
    /// The mean difference from the `against` runs (these − those), when there are any.
    pub difference: Option<f64>,
    /// Its standard error from the pairs' differences (common random numbers).
    pub difference_se: Option<f64>,
    /// What its error would be were the two sets not paired: both means' errors combined.
    pub unpaired_se: Option<f64>,
}

/// A set of replicates pooled, and compared with another set when one is given.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Pooled {
    /// The scene's name.
    pub scene: String,
    /// The replicates' setting, in words (cells per rock, softened-rock factor, ...).
    pub setting: String,
    /// Their seeds in order (`null` for a summary written before summaries kept the seed).
    pub seeds: Vec<Option<u64>>,
    /// The compared set's setting in words, when there is one.
    pub against: Option<String>,
    /// How the compared runs were paired with these: "seed" or "order" (a summary without
    /// its seed pairs by the order given).
    pub paired_by: Option<String>,
    /// Every response pooled.
    pub responses: Vec<PooledResponse>,
}

/// Every response pooled: the sweep's five with their own errors, then the fines share, the
/// hold-up at the end and the two costs, which runs give no errors for.
fn responses() -> Vec<(&'static str, &'static str, super::accuracy::Response)> {
    let mut list: Vec<(&str, &str, super::accuracy::Response)> = RESPONSES.to_vec();
    list.push(("fines share", "share of the product", |r| {
        (r.fines_share(), None)
    }));
    list.push(("hold-up at the end", "kg", |r| (r.holdup_kg, None)));
    list.push(("work", Cost::Work.axis(), |r| (Cost::Work.of(r), None)));
    list.push(("wall time", Cost::Wall.axis(), |r| (Cost::Wall.of(r), None)));
    list
}

/// The fields that make a run's operating point: scene, CSS, speed, feed.
fn operating_point(r: &Summary) -> Vec<(&'static str, String)> {
    vec![
        ("scene", r.scene.clone()),
        ("CSS (mm)", format!("{}", r.css_mm)),
        ("eccentric speed (rpm)", format!("{}", r.speed_rpm)),
        ("feed rate (t/h)", format!("{}", r.feed_tph)),
    ]
}

/// Whether two runs simulated the same time: a leg ends at the step that reaches its time,
/// and seeds that feed different rocks take different steps, so within the longer step.
fn same_time(a: (&Summary, &str), b: (&Summary, &str)) -> Result<(), String> {
    if (a.0.sim_s - b.0.sim_s).abs() <= a.0.dt_s.max(b.0.dt_s) + 1e-9 {
        return Ok(());
    }
    Err(format!(
        "{} and {} are not runs of one leg: {} s simulated against {} s",
        a.1, b.1, a.0.sim_s, b.0.sim_s
    ))
}

/// The fields that make a run's fidelity: what a comparison of two settings varies.
fn fidelity(r: &Summary) -> Vec<(&'static str, String)> {
    vec![
        ("backend", r.backend.clone()),
        ("bond law", r.law.clone()),
        ("cells per rock", format!("{}", r.cells_per_rock)),
        ("softened-rock factor", format!("{}", r.material_scale)),
        ("time-step safety", format!("{}", r.time_step_safety)),
        ("whole rocks", format!("{}", r.whole_rocks)),
        ("refinement into", format!("{}", r.refine_into)),
    ]
}

/// A setting in words, for the report.
pub fn setting_words(r: &Summary) -> String {
    format!(
        "{} cells per rock, s = {}, safety {}{}",
        r.cells_per_rock,
        r.material_scale,
        r.time_step_safety,
        r.resolution_words()
    )
}

/// The first field in which `b` differs from `a`, as a message naming both runs.
fn differs(
    fields: fn(&Summary) -> Vec<(&'static str, String)>,
    a: (&Summary, &str),
    b: (&Summary, &str),
) -> Result<(), String> {
    for ((name, x), (_, y)) in fields(a.0).into_iter().zip(fields(b.0)) {
        if x != y {
            return Err(format!(
                "{} and {} are not runs of one setting: {name} {x} against {y}",
                a.1, b.1
            ));
        }
    }
    Ok(())
}

/// The seeds of `runs`, refused when two of them share one (the same stream twice is one
/// replicate, not two).
fn distinct_seeds(runs: &[(Summary, String)]) -> Result<Vec<Option<u64>>, String> {
    let seeds: Vec<Option<u64>> = runs.iter().map(|r| r.0.seed).collect();
    for (i, s) in seeds.iter().enumerate() {
        if let Some(j) = seeds[..i].iter().position(|t| s.is_some() && t == s) {
            return Err(format!(
                "{} and {} both ran seed {}: the same random stream twice is one replicate",
                runs[j].1,
                runs[i].1,
                s.unwrap_or_default()
            ));
        }
    }
    Ok(seeds)
}

/// Pool `runs` (each a summary with the name to call it by, say its path): at least two,
/// one setting, distinct seeds. With `against`, the same number of runs of another (or the
/// same) fidelity at the same operating point and time, paired with `runs` by seed where
/// every summary has its seed, by order otherwise.
pub fn pool(
    runs: &[(Summary, String)],
    against: Option<&[(Summary, String)]>,
) -> Result<Pooled, String> {
    let first = runs
        .first()
        .ok_or("replicates needs at least two runs; none given")?;
    if runs.len() < 2 {
        return Err(format!(
            "replicates needs at least two runs, one given ({})",
            first.1
        ));
    }
    for r in &runs[1..] {
        differs(operating_point, (&first.0, &first.1), (&r.0, &r.1))?;
        same_time((&first.0, &first.1), (&r.0, &r.1))?;
        differs(fidelity, (&first.0, &first.1), (&r.0, &r.1))?;
    }
    let seeds = distinct_seeds(runs)?;
    let paired: Option<(Vec<&(Summary, String)>, &str)> = match against {
        None => None,
        Some(other) => {
            if other.len() != runs.len() {
                return Err(format!(
                    "{} runs against {}: a paired comparison needs as many of each",
                    runs.len(),
                    other.len()
                ));
            }
            let o0 = &other[0];
            for r in other {
                differs(operating_point, (&first.0, &first.1), (&r.0, &r.1))?;
                same_time((&first.0, &first.1), (&r.0, &r.1))?;
                differs(fidelity, (&o0.0, &o0.1), (&r.0, &r.1))?;
            }
            distinct_seeds(other)?;
            let by_seed =
                seeds.iter().all(Option::is_some) && other.iter().all(|r| r.0.seed.is_some());
            if by_seed {
                let mut ordered = Vec::with_capacity(runs.len());
                for (s, r) in seeds.iter().zip(runs) {
                    let m = other.iter().find(|o| o.0.seed == *s).ok_or_else(|| {
                        format!(
                            "{} ran seed {}, and no run it is compared with did",
                            r.1,
                            s.unwrap_or_default()
                        )
                    })?;
                    ordered.push(m);
                }
                Some((ordered, "seed"))
            } else {
                Some((other.iter().collect(), "order"))
            }
        }
    };
    let responses = responses()
        .into_iter()
        .map(|(name, unit, read)| {
            let (x, own): (Vec<f64>, Vec<Option<f64>>) = runs.iter().map(|r| read(&r.0)).unzip();
            let e = replicate_mean(&x);
            let own_se = own
                .iter()
                .map(|s| s.map(|s| s * s))
                .sum::<Option<f64>>()
                .map(|ss| (ss / own.len() as f64).sqrt());
            let (mut difference, mut difference_se, mut unpaired_se) = (None, None, None);
            if let Some((other, _)) = &paired {
                let y: Vec<f64> = other.iter().map(|r| read(&r.0).0).collect();
                let d = paired_difference(&x, &y);
                difference = Some(d.mean);
                difference_se = d.se;
                unpaired_se = e.se.zip(replicate_mean(&y).se).map(|(a, b)| a.hypot(b));
            }
            PooledResponse {
                name: name.to_string(),
                unit: unit.to_string(),
                mean: e.mean,
                se: e.se,
                sd: e.se.map(|s| s * (e.n as f64).sqrt()),
                own_se,
                difference,
                difference_se,
                unpaired_se,
            }
        })
        .collect();
    Ok(Pooled {
        scene: first.0.scene.clone(),
        setting: setting_words(&first.0),
        seeds,
        against: paired.as_ref().map(|(o, _)| setting_words(&o[0].0)),
        paired_by: paired.map(|(_, how)| how.to_string()),
        responses,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run of the lab's default setting on `seed` with power `p` (kW) and its own error.
    fn run(seed: Option<u64>, p: f64, own: f64) -> (Summary, String) {
        let s = Summary {
            scene: "lab".into(),
            backend: "cpu".into(),
            law: "linear-softening".into(),
            cells_per_rock: 8,
            material_scale: 0.001,
            time_step_safety: 0.5,
            css_mm: 7.0,
            speed_rpm: 600.0,
            feed_tph: 0.1,
            sim_s: 3.0,
            dt_s: 2.5e-6,
            wall_s: 150.0,
            cell_steps_per_s: 1e5,
            power_kw: p,
            power_kw_se: Some(own),
            product_kg: 2.0,
            fines_kg: 0.5 * p,
            seed,
            ..Summary::default()
        };
        (s, format!("run-{}", seed.unwrap_or(0)))
    }

    fn response<'a>(p: &'a Pooled, name: &str) -> &'a PooledResponse {
        p.responses.iter().find(|r| r.name == name).unwrap()
    }

    #[test]
    fn replicates_pool_to_the_textbook_mean_and_error() {
        let runs: Vec<_> = [1.0, 2.0, 3.0, 4.0]
            .iter()
            .zip(1..)
            .map(|(p, s)| run(Some(s), *p, if s % 2 == 0 { 0.2 } else { 0.1 }))
            .collect();
        let pooled = pool(&runs, None).unwrap();
        let power = response(&pooled, "power draw");
        assert_eq!(power.mean, 2.5);
        assert!((power.se.unwrap() - (5.0f64 / 12.0).sqrt()).abs() < 1e-15);
        assert!((power.sd.unwrap() - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        // The runs' own errors 0.1, 0.2, 0.2, 0.1 in root mean square: √0.025.
        assert!((power.own_se.unwrap() - 0.025f64.sqrt()).abs() < 1e-15);
        // Fines 0.5 p kg of 2 kg of product: a quarter of the mean power.
        assert!((response(&pooled, "fines share").mean - 0.625).abs() < 1e-15);
        assert_eq!(response(&pooled, "work").mean, 5e6);
        assert_eq!(response(&pooled, "fines share").own_se, None);
        assert_eq!(pooled.seeds, vec![Some(1), Some(2), Some(3), Some(4)]);
        assert!(pooled.against.is_none() && power.difference.is_none());
    }

    #[test]
    fn pairs_are_matched_by_seed_and_their_shared_scatter_taken_out() {
        let runs: Vec<_> = (1..=4).map(|s| run(Some(s), s as f64 * 3.0, 0.1)).collect();
        // The other setting draws 0.5 kW more on every seed, given in another order.
        let mut other: Vec<_> = (1..=4)
            .rev()
            .map(|s| run(Some(s), s as f64 * 3.0 + 0.5, 0.1))
            .collect();
        for o in &mut other {
            o.0.whole_rocks = true;
        }
        let pooled = pool(&runs, Some(&other)).unwrap();
        let power = response(&pooled, "power draw");
        assert_eq!(power.difference, Some(-0.5));
        assert_eq!(power.difference_se, Some(0.0));
        assert!(power.unpaired_se.unwrap() > 2.0);
        assert_eq!(pooled.paired_by.as_deref(), Some("seed"));
        assert!(pooled.against.as_deref().unwrap().contains("whole rocks"));
        // Without seeds the pairs are taken in the order given: here a shifted stream.
        let bare: Vec<_> = runs.iter().map(|r| run(None, r.0.power_kw, 0.1)).collect();
        let mut bare_other: Vec<_> = other.iter().map(|r| run(None, r.0.power_kw, 0.1)).collect();
        bare_other[0].1 = "other-0".into();
        let by_order = pool(&bare, Some(&bare_other)).unwrap();
        assert_eq!(by_order.paired_by.as_deref(), Some("order"));
        assert_ne!(response(&by_order, "power draw").difference_se, Some(0.0));
    }

    #[test]
    fn what_is_not_a_set_of_replicates_is_refused_with_the_reason() {
        let one = [run(Some(1), 1.0, 0.1)];
        assert!(pool(&one, None).unwrap_err().contains("at least two runs"));
        assert!(pool(&[], None).unwrap_err().contains("at least two runs"));
        let mut finer = run(Some(2), 1.0, 0.1);
        finer.0.cells_per_rock = 16;
        let e = pool(&[one[0].clone(), finer], None).unwrap_err();
        assert!(e.contains("cells per rock 8 against 16"), "{e}");
        let mut wider = run(Some(2), 1.0, 0.1);
        wider.0.css_mm = 9.0;
        let e = pool(&[one[0].clone(), wider], None).unwrap_err();
        assert!(e.contains("CSS (mm) 7 against 9"), "{e}");
        let twice = [run(Some(3), 1.0, 0.1), run(Some(3), 2.0, 0.1)];
        let e = pool(&twice, None).unwrap_err();
        assert!(e.contains("both ran seed 3"), "{e}");
        let runs = [run(Some(1), 1.0, 0.1), run(Some(2), 2.0, 0.1)];
        let e = pool(&runs, Some(&runs[..1])).unwrap_err();
        assert!(e.contains("2 runs against 1"), "{e}");
        let e = pool(
            &runs,
            Some(&[run(Some(1), 1.0, 0.1), run(Some(5), 1.0, 0.1)]),
        )
        .unwrap_err();
        assert!(e.contains("ran seed 2, and no run"), "{e}");
        // A comparison at another operating point is no comparison of fidelities.
        let mut slower = [run(Some(1), 1.0, 0.1), run(Some(2), 2.0, 0.1)];
        for r in &mut slower {
            r.0.speed_rpm = 500.0;
        }
        let e = pool(&runs, Some(&slower)).unwrap_err();
        assert!(e.contains("eccentric speed (rpm) 600 against 500"), "{e}");
        // Legs one step apart are one leg; two steps apart are not.
        let mut longer = run(Some(2), 2.0, 0.1);
        longer.0.sim_s += 2.4e-6;
        assert!(pool(&[runs[0].clone(), longer.clone()], None).is_ok());
        longer.0.sim_s += 2.4e-6;
        let e = pool(&[runs[0].clone(), longer], None).unwrap_err();
        assert!(e.contains("not runs of one leg"), "{e}");
    }
}
