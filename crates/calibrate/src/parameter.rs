//! The parameters a calibration fits: rig key paths (as `touchdown simulate
//! --set` takes them), their bounds and scale, and the normalised
//! coordinates the optimiser works in.

use serde::{Deserialize, Serialize};
use toml::Value;

/// How a parameter maps to the optimiser's coordinate `u` in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scale {
    /// `x = min + u (max - min)`.
    Linear,
    /// `x = min (max / min)^u`: for a stiffness or damping known to a
    /// factor, not to a term.
    Log,
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Parameter {
    /// Key path into the rig (`backup_bearings[*].support_stiffness_n_m`).
    pub key: String,
    /// Lower bound, in the key's unit.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// How the optimiser's coordinate maps to the value (linear or log).
    pub scale: Scale,
    /// Starting value (default: the middle of the bounds in `scale`).
    pub start: f64,
}

impl Parameter {
    /// Checks bounds, scale and start; the message names the key of the
    /// parameter's table that is wrong (`min`, `max`, `start`).
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for (k, v) in [("min", self.min), ("max", self.max), ("start", self.start)] {
            if !v.is_finite() {
                return Err((k, format!("must be finite, got {v}")));
            }
        }
        if self.min >= self.max {
            return Err((
                "max",
                format!(
                    "bounds reversed or empty: min = {} is not below max = {}",
                    self.min, self.max
                ),
            ));
        }
        if self.scale == Scale::Log && self.min <= 0.0 {
            return Err((
                "min",
                format!("a log scale needs positive bounds, got min = {}", self.min),
            ));
        }
        if !(self.min..=self.max).contains(&self.start) {
            return Err((
                "start",
                format!(
                    "{} is outside the bounds [{}, {}]",
                    self.start, self.min, self.max
                ),
            ));
        }
        Ok(())
    }

    /// The middle of the bounds in the parameter's scale.
    pub fn middle(min: f64, max: f64, scale: Scale) -> f64 {
        match scale {
            Scale::Linear => 0.5 * (min + max),
            Scale::Log => (min * max).sqrt(),
        }
    }

    /// The value at normalised coordinate `u` (clamped to `[0, 1]`).
    pub fn value(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        match self.scale {
            Scale::Linear => self.min + u * (self.max - self.min),
            Scale::Log => (self.min.ln() + u * (self.max / self.min).ln()).exp(),
        }
        .clamp(self.min, self.max)
    }

    /// The normalised coordinate of value `x`.
    pub fn coordinate(&self, x: f64) -> f64 {
        match self.scale {
            Scale::Linear => (x - self.min) / (self.max - self.min),
            Scale::Log => (x / self.min).ln() / (self.max / self.min).ln(),
        }
    }

    /// The override that sets this parameter to `x`.
    pub fn set(&self, x: f64) -> (String, Value) {
        (self.key.clone(), Value::Float(x))
    }
}

/// Folds an unbounded optimiser coordinate into `[0, 1]` by reflection at
/// the bounds (a triangle wave): continuous, so that a candidate beyond a
/// bound scores like its mirror image inside, and the optimiser never
/// leaves the bounds.
pub(crate) fn reflect(u: f64) -> f64 {
    if !u.is_finite() {
        return 0.5;
    }
    let p = u.rem_euclid(2.0);
    if p <= 1.0 {
        p
    } else {
        2.0 - p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinates_round_trip_and_reflect() {
        let p = Parameter {
            key: "k".into(),
            min: 1e6,
            max: 1e8,
            scale: Scale::Log,
            start: 1e7,
        };
        assert!((p.value(0.5) - 1e7).abs() < 1e-3);
        assert!((p.coordinate(1e7) - 0.5).abs() < 1e-12);
        assert_eq!(p.value(-3.0), 1e6);
        let q = Parameter {
            scale: Scale::Linear,
            min: 0.0,
            max: 2.0,
            start: 1.0,
            ..p.clone()
        };
        assert_eq!(q.value(0.25), 0.5);
        assert!((reflect(1.2) - 0.8).abs() < 1e-12);
        assert!((reflect(-0.3) - 0.3).abs() < 1e-12);
        assert!((reflect(2.1) - 0.1).abs() < 1e-12);
        let mut r = q.clone();
        r.min = 3.0;
        assert_eq!(r.check().unwrap_err().0, "max");
        let mut r = p.clone();
        r.min = -1.0;
        assert_eq!(r.check().unwrap_err().0, "min");
        let mut r = p;
        r.start = 1.0;
        assert_eq!(r.check().unwrap_err().0, "start");
    }
}
