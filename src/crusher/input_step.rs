//! Steps of the machine's inputs at set times in a run: the DEM step runs that the
//! reduced-order crusher's transient is fitted to (`conecrusher run --step`). Written on the
//! command line as `INPUT:VALUE@TIME`, with INPUT one of `css` (mm), `speed` (rpm) and `feed`
//! (t/h), and TIME in simulated seconds.

use super::Crusher;
use serde::{Deserialize, Serialize};

/// Which input a step sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Input {
    /// The closed-side setting, mm (the hydraulics move the mantle at the scene's rate).
    Css,
    /// The eccentric speed, rpm.
    Speed,
    /// The feed rate, t/h.
    Feed,
}

impl Input {
    /// The name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Input::Css => "css",
            Input::Speed => "speed",
            Input::Feed => "feed",
        }
    }

    /// The unit of its value.
    pub fn unit(self) -> &'static str {
        match self {
            Input::Css => "mm",
            Input::Speed => "rpm",
            Input::Feed => "t/h",
        }
    }
}

/// One step: `input` is set to `value` (mm, rpm or t/h) when the run reaches `at_s` (s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputStep {
    /// The input.
    pub input: Input,
    /// Its new value, in the input's unit.
    pub value: f64,
    /// Simulated time of the step, s.
    pub at_s: f64,
}

impl InputStep {
    /// Parse `INPUT:VALUE@TIME`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || {
            format!("a step is INPUT:VALUE@TIME with INPUT css (mm), speed (rpm) or feed (t/h), got {text:?}")
        };
        let (name, rest) = text.split_once(':').ok_or_else(bad)?;
        let (value, at) = rest.split_once('@').ok_or_else(bad)?;
        let input = match name.trim() {
            "css" => Input::Css,
            "speed" => Input::Speed,
            "feed" => Input::Feed,
            _ => return Err(bad()),
        };
        let value: f64 = value.trim().parse().map_err(|_| bad())?;
        let at_s: f64 = at.trim().parse().map_err(|_| bad())?;
        if !(value.is_finite() && value >= 0.0) {
            return Err(format!("the step {text:?} needs a value ≥ 0"));
        }
        if input == Input::Css && value <= 0.0 {
            return Err(format!("the step {text:?} needs a positive CSS"));
        }
        if !(at_s.is_finite() && at_s > 0.0) {
            return Err(format!("the step {text:?} needs a time > 0 s"));
        }
        Ok(InputStep { input, value, at_s })
    }

    /// Parse a comma-separated list, refusing two steps of one input at the same time; the
    /// steps come back in time order.
    pub fn parse_list(text: &str) -> Result<Vec<Self>, String> {
        let mut steps = text
            .split(',')
            .map(Self::parse)
            .collect::<Result<Vec<_>, _>>()?;
        steps.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        for (i, a) in steps.iter().enumerate() {
            if steps[i + 1..]
                .iter()
                .any(|b| b.input == a.input && b.at_s == a.at_s)
            {
                return Err(format!("two steps of {} at {} s", a.input.name(), a.at_s));
            }
        }
        Ok(steps)
    }

    /// Set the input on `c` (its own checks refuse an impossible combination, such as feed
    /// with the eccentric stopped).
    pub fn apply(&self, c: &mut Crusher) -> Result<(), String> {
        let r = match self.input {
            Input::Css => c.set_css_mm(self.value),
            Input::Speed => c.set_speed_rpm(self.value),
            Input::Feed => c.set_feed_tph(self.value),
        };
        r.map_err(|e| {
            format!(
                "the step of {} to {} {} at {} s: {e}",
                self.input.name(),
                self.value,
                self.input.unit(),
                self.at_s
            )
        })
    }
}

/// What a step run did: the inputs it began with and its steps, written beside its time
/// series as `input_steps.json` so that a fit can replay the same history.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepRun {
    /// CSS at the start, mm.
    pub css_mm: f64,
    /// Eccentric speed at the start, rpm.
    pub speed_rpm: f64,
    /// Feed rate at the start, t/h.
    pub feed_tph: f64,
    /// The steps, in time order.
    pub steps: Vec<InputStep>,
}

impl StepRun {
    /// The CSS (mm), speed (rpm) and feed (t/h) set at time `t` (s): the start's, with every
    /// step at or before `t` applied.
    pub fn inputs_at(&self, t: f64) -> (f64, f64, f64) {
        let (mut css, mut speed, mut feed) = (self.css_mm, self.speed_rpm, self.feed_tph);
        for s in self.steps.iter().filter(|s| s.at_s <= t) {
            match s.input {
                Input::Css => css = s.value,
                Input::Speed => speed = s.value,
                Input::Feed => feed = s.value,
            }
        }
        (css, speed, feed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_parse_sort_and_replay() {
        let steps = InputStep::parse_list("feed:0.2@3, css:8@1.5").unwrap();
        assert_eq!(steps[0].input, Input::Css);
        assert_eq!(steps[1].at_s, 3.0);
        let run = StepRun {
            css_mm: 7.0,
            speed_rpm: 600.0,
            feed_tph: 0.1,
            steps,
        };
        assert_eq!(run.inputs_at(1.0), (7.0, 600.0, 0.1));
        assert_eq!(run.inputs_at(2.0), (8.0, 600.0, 0.1));
        assert_eq!(run.inputs_at(3.0), (8.0, 600.0, 0.2));
    }

    #[test]
    fn bad_steps_are_refused_with_the_form() {
        for bad in [
            "feed=0.2@3",
            "flow:1@2",
            "css:0@1",
            "feed:0.2@0",
            "feed:x@1",
        ] {
            let e = InputStep::parse(bad).unwrap_err();
            assert!(e.contains("step"), "{bad}: {e}");
        }
        assert!(InputStep::parse_list("feed:0.2@3,feed:0.3@3").is_err());
    }
}
