//! The fast fidelity: a reduced-order cone crusher whose parameters are fitted to the scene's
//! own DEM runs. A chamber hold-up state in well-mixed stages ([`chamber`], the stages
//! fitted to DEM step runs in [`transient`]),
//! Whiten's classification and breakage of the discharged stream ([`breakage`]), and power,
//! pressure and crushing force as power laws in the hold-up, speed and CSS ([`response`]),
//! put together in [`model::Surrogate`]. Mass is kept exactly: what is fed is product,
//! hold-up or queue to the rounding of a few subtractions.

pub mod breakage;
pub mod calibration;
pub mod chamber;
pub mod fit;
pub mod model;
pub mod response;
pub mod summary;
pub mod transient;

pub use model::{Inputs, Model, Outputs, Surrogate, Transient};

#[cfg(test)]
mod tests {
    use super::breakage::BreakageParams;
    use super::model::{Range, Ranges};
    use super::response::{PowerLaw, Reference};
    use super::*;

    fn law(empty: f64, c: f64, a: f64, b: f64, g: f64) -> PowerLaw {
        PowerLaw {
            empty,
            coefficient: c,
            holdup_exponent: a,
            speed_exponent: b,
            css_exponent: g,
        }
    }

    /// A lab-sized model (numbers of the order the lab scene's DEM gives).
    fn model() -> Model {
        let range = |min, max| Range { min, max };
        Model {
            reference: Reference {
                holdup_kg: 0.02,
                speed_rpm: 600.0,
                css_m: 0.007,
            },
            residence_s: law(0.0, 1.5, 0.0, -0.5, -1.0),
            max_holdup_kg: 0.2,
            // Away from the fit's start (0.8, 2.2, 2.3, 0.2), so that the fit must search.
            breakage: BreakageParams {
                k1_per_css: 0.65,
                k2_per_css: 2.6,
                k3: 1.8,
                t10: 0.3,
                dust_fraction: 0.04,
                dust_size_m: Some(0.0015),
            },
            mantle_power_w: law(0.0, 2.0, 1.0, 1.0, -0.5),
            pressure_pa: law(17_800.0, 2_000.0, 1.0, 0.0, -0.5),
            crushing_force_n: law(0.0, 20.0, 1.0, 0.0, -0.5),
            ranges: Ranges {
                css_m: range(0.005, 0.009),
                speed_rpm: range(400.0, 800.0),
                feed_kg_s: range(0.01, 0.05),
            },
            transient: Default::default(),
        }
    }

    fn sieves() -> Vec<f64> {
        (0..10).map(|k| 1e-3 * 2f64.powf(k as f64 / 2.0)).collect()
    }

    /// The lab scene's feed: 10 to 16 mm, uniform in mass between the two sieves round it.
    fn inputs(css_m: f64, feed_kg_s: f64) -> Inputs {
        let s = sieves();
        let feed_passing = s
            .iter()
            .map(|&x| ((x - 0.0113) / (0.016 - 0.0113)).clamp(0.0, 1.0))
            .collect();
        Inputs {
            css_m,
            speed_rpm: 600.0,
            feed_kg_s,
            feed_passing,
        }
    }

    #[test]
    fn fed_is_product_plus_holdup_plus_queue_at_every_step_through_steps_and_a_choke() {
        let mut s = Surrogate::new(model(), &sieves(), 0.032).unwrap();
        for k in 0..2000 {
            // A feed step to a rate the chamber cannot hold (Fτ = 0.6 kg > 0.2 kg), then back,
            // and a CSS step.
            let feed = if (500..1000).contains(&k) { 0.4 } else { 0.02 };
            let css = if k < 1500 { 0.007 } else { 0.005 };
            s.step(&inputs(css, feed), 0.01).unwrap();
            let st = &s.state;
            let stored = st.product_kg + st.chamber.holdup() + st.chamber.queued();
            assert!(
                (st.fed_kg - stored).abs() <= 1e-12 * st.fed_kg,
                "step {k}: fed {} against {stored}",
                st.fed_kg
            );
            assert!(st
                .product_passing_kg
                .iter()
                .all(|x| *x <= st.product_kg * (1.0 + 1e-12)));
            if (600..1000).contains(&k) {
                assert!(st.outputs.choked && st.chamber.holdup() <= 0.2 + 1e-12);
            }
        }
    }

    #[test]
    fn the_steady_holdup_is_the_feed_times_the_residence_time() {
        let mut s = Surrogate::new(model(), &sieves(), 0.032).unwrap();
        for _ in 0..3000 {
            s.step(&inputs(0.007, 0.02), 0.01).unwrap();
        }
        // τ = 1.5 s at the reference: M = Fτ = 0.03 kg, and the product rate is the feed's.
        let o = &s.state.outputs;
        assert!((o.holdup_kg - 0.03).abs() < 1e-9, "{}", o.holdup_kg);
        assert!((o.throughput_kg_s - 0.02).abs() < 1e-9);
        assert!(!o.choked);
        // The power law at that hold-up: 2 W × (0.03 / 0.02).
        assert!(
            (o.mantle_power_w - 3.0).abs() < 1e-6,
            "{}",
            o.mantle_power_w
        );
    }

    #[test]
    fn a_tighter_css_makes_a_finer_product_and_nothing_leaves_above_k2() {
        let mut p80 = Vec::new();
        for css in [0.005, 0.009] {
            let mut s = Surrogate::new(model(), &sieves(), 0.032).unwrap();
            for _ in 0..2000 {
                s.step(&inputs(css, 0.02), 0.01).unwrap();
            }
            let o = &s.state.outputs;
            // Everything passes the first sieve at or above K2 = 2.6 CSS.
            let k2 = 2.6 * css;
            for (x, y) in sieves().iter().zip(&o.psd) {
                if *x >= k2 * 1.5 {
                    assert!((y - 1.0).abs() < 1e-12, "{x}: {y}");
                }
            }
            p80.push(o.p80_m);
        }
        assert!(p80[0] < p80[1], "{p80:?}");
    }

    #[test]
    fn a_stopped_eccentric_discharges_nothing_and_a_restored_state_repeats_exactly() {
        let mut s = Surrogate::new(model(), &sieves(), 0.032).unwrap();
        let mut stop = inputs(0.007, 0.02);
        stop.speed_rpm = 0.0;
        s.step(&stop, 0.5).unwrap();
        assert_eq!(s.state.product_kg, 0.0);
        assert!((s.state.chamber.holdup() - 0.01).abs() < 1e-15);
        for _ in 0..50 {
            s.step(&inputs(0.007, 0.02), 0.02).unwrap();
        }
        let saved = serde_json::to_string(&s).unwrap();
        let mut a = s.clone();
        let mut b: Surrogate = serde_json::from_str(&saved).unwrap();
        for _ in 0..100 {
            a.step(&inputs(0.006, 0.03), 0.02).unwrap();
            b.step(&inputs(0.006, 0.03), 0.02).unwrap();
        }
        assert_eq!(a.state, b.state);
    }

    /// The model's own steady states as DEM points: the fit must give them back.
    #[test]
    fn a_fit_to_the_models_own_steady_states_gives_the_model_back() {
        use super::fit::{fit, DemPoint, EmptyMachine};
        let truth = model();
        let mut points = Vec::new();
        for css in [0.005, 0.007, 0.009] {
            for speed in [500.0, 700.0] {
                for feed in [0.01, 0.03] {
                    let mut s = Surrogate::new(truth.clone(), &sieves(), 0.032).unwrap();
                    let mut i = inputs(css, feed);
                    i.speed_rpm = speed;
                    for _ in 0..4000 {
                        s.step(&i, 0.01).unwrap();
                    }
                    let o = &s.state.outputs;
                    points.push(DemPoint {
                        css_m: css,
                        speed_rpm: speed,
                        feed_kg_s: feed,
                        feed_passing: i.feed_passing.clone(),
                        holdup_kg: o.holdup_kg,
                        throughput_kg_s: o.throughput_kg_s,
                        mantle_power_w: o.mantle_power_w,
                        pressure_pa: o.pressure_pa,
                        crushing_force_n: o.crushing_force_n,
                        product_passing: o.psd.clone(),
                    });
                }
            }
        }
        let empty = EmptyMachine {
            mantle_power_w: 0.0,
            pressure_pa: 17_800.0,
            crushing_force_n: 0.0,
        };
        let (m, res) = fit(&points, &empty, &sieves(), 0.032, 0.2, Some(0.0015)).unwrap();
        for r in &res {
            assert!(r.residence_rel.abs() < 1e-6, "{r:?}");
            assert!(r.mantle_power_rel.abs() < 1e-6, "{r:?}");
            assert!(r.pressure_rel.abs() < 1e-6, "{r:?}");
            assert!(r.psd_max_abs < 1e-6, "{r:?}");
        }
        // The laws are the same functions about another reference point.
        let at = |l: &PowerLaw, r: &Reference| l.at(r, 0.04, 650.0, 0.006);
        let want = at(&truth.mantle_power_w, &truth.reference);
        assert!((at(&m.mantle_power_w, &m.reference) - want).abs() < 1e-6 * want);
        assert_eq!(
            m.ranges.css_m,
            Range {
                min: 0.005,
                max: 0.009
            }
        );
        let (b, t) = (m.breakage, truth.breakage);
        for (got, want) in [
            (b.k1_per_css, t.k1_per_css),
            (b.k2_per_css, t.k2_per_css),
            (b.k3, t.k3),
            (b.t10, t.t10),
            (b.dust_fraction, t.dust_fraction),
        ] {
            assert!((got - want).abs() < 1e-5 * want, "{b:?} against {t:?}");
        }
    }

    #[test]
    fn bad_inputs_are_refused_with_a_reason() {
        let mut s = Surrogate::new(model(), &sieves(), 0.032).unwrap();
        assert!(s.step(&inputs(0.0, 0.02), 0.01).is_err());
        assert!(s.step(&inputs(0.007, -1.0), 0.01).is_err());
        assert!(s.step(&inputs(0.007, 0.02), 0.0).is_err());
        let mut short = inputs(0.007, 0.02);
        short.feed_passing.pop();
        assert!(s.step(&short, 0.01).unwrap_err().contains("sieves"));
        assert_eq!(s.state.time_s, 0.0, "a refused step moved the state");
    }
}
