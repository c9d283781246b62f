//! The figures of a drop that a measured log and a simulated drop are
//! compared on, computed the same way from both: Vval(n), Vvala and the
//! regime times from the severity engine (as `touchdown analyze` has them),
//! and from the positions alone the first impact and the first bounce.

use serde::{Deserialize, Serialize};
use touchdown_severity::{Regime, RegimeParams};

/// The figures of one backup bearing over a drop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BearingDrop {
    /// The backup bearing's name in the rig (`bb_left`).
    pub name: String,
    /// Vval(n), 1/s (`None`: the drop is shorter than a window).
    pub vval_per_s: Option<f64>,
    /// Vvala, 1/s.
    pub vvala_per_s: Option<f64>,
    /// Time in each regime, s, in the order of [`Regime::ALL`].
    pub regime_times_s: [f64; 5],
    /// The regime changes, `(s after delevitation, regime name)`.
    pub regime_changes: Vec<(f64, String)>,
    /// First impact, s after delevitation ([`Impacts`]).
    pub first_impact_s: Option<f64>,
    /// First bounce height, m ([`Impacts`]).
    pub bounce_height_m: Option<f64>,
    /// Depth of the first impact beyond the clearance circle, m
    /// ([`Impacts::impact_depth_m`]).
    pub impact_depth_m: Option<f64>,
}

/// The figures of a drop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DropFigures {
    /// Per backup bearing, in the rig's order.
    pub bearings: Vec<BearingDrop>,
    /// Speed lost from delevitation to the end, rpm (`None`: the log has no
    /// speed column).
    pub speed_decay_rpm: Option<f64>,
    /// The event's length, s.
    pub duration_s: f64,
    /// The regime classifier's window, s.
    pub window_s: f64,
}

impl DropFigures {
    /// The bearing named `name`.
    pub fn bearing(&self, name: &str) -> Option<&BearingDrop> {
        self.bearings.iter().find(|b| b.name == name)
    }
}

impl BearingDrop {
    /// The regime changes as the classifier's regimes.
    pub fn changes(&self) -> Vec<(f64, Regime)> {
        self.regime_changes
            .iter()
            .filter_map(|(t, n)| crate::sequence::regime_named(n).ok().map(|r| (*t, r)))
            .collect()
    }
}

/// First impact, bounce and impact depth from the positions of one
/// bearing.
///
/// Contact is the regime classifier's: eccentricity `e = |p|/c` at or above
/// its `contact_eccentricity` (0.95). The first impact is where `e`, linear
/// between samples, first reaches that level. Within one classifier window
/// (50 ms) after it:
///
/// * the **bounce height** is the largest rebound below the contact level,
///   `max (e_contact - e) c` (0 when the rotor stays in contact);
/// * the **impact depth** is how far the first contact (until `e` falls
///   below the contact level) takes the centre beyond the clearance circle,
///   `(e_max - 1) c`: the support and the contact giving way, a measure of
///   their stiffness.
///
/// Both are maxima over a window that starts at a continuous instant, so
/// they change continuously with the rig's parameters (a threshold-defined
/// "first flight" would jump when a dip grazes the threshold), which an
/// optimiser needs.
#[derive(Debug, Clone)]
pub struct Impacts {
    clearance_m: f64,
    contact: f64,
    window_s: f64,
    first_impact_s: Option<f64>,
    /// Still in the first contact.
    in_first_contact: bool,
    /// Largest eccentricity in the first contact.
    peak: f64,
    /// Largest `e_contact - e` in the window.
    rebound: f64,
    /// The previous sample's `(t, e)`.
    last: Option<(f64, f64)>,
}

impl Impacts {
    /// For a bearing of radial clearance `clearance_m` sampled at `fs_hz`.
    pub fn new(clearance_m: f64, fs_hz: f64) -> Impacts {
        let params = RegimeParams::at_rate(fs_hz);
        Impacts {
            clearance_m,
            contact: params.contact_eccentricity,
            window_s: params.window as f64 / fs_hz,
            first_impact_s: None,
            in_first_contact: false,
            peak: 0.0,
            rebound: 0.0,
            last: None,
        }
    }

    /// One sample, `t_s` after delevitation.
    pub fn push(&mut self, t_s: f64, x_m: f64, y_m: f64) {
        let e = x_m.hypot(y_m) / self.clearance_m;
        if !e.is_finite() {
            return;
        }
        let last = self.last.replace((t_s, e));
        let Some(t1) = self.first_impact_s else {
            if e >= self.contact {
                // Where e, linear between the samples, reaches the contact
                // level (the sampled instant would be up to a sample late,
                // and a fit would see steps).
                let t1 = match last {
                    Some((t0, e0)) if e0 < self.contact && e > e0 => {
                        t0 + (self.contact - e0) / (e - e0) * (t_s - t0)
                    }
                    _ => t_s,
                };
                self.first_impact_s = Some(t1);
                self.in_first_contact = true;
                self.peak = e;
            }
            return;
        };
        if t_s - t1 > self.window_s {
            return;
        }
        if e >= self.contact {
            if self.in_first_contact {
                self.peak = self.peak.max(e);
            }
        } else {
            self.in_first_contact = false;
            self.rebound = self.rebound.max(self.contact - e);
        }
    }

    /// `(first impact s, bounce height m)` (`None`: no impact).
    pub fn finish(&self) -> (Option<f64>, Option<f64>) {
        (
            self.first_impact_s,
            self.first_impact_s.map(|_| self.rebound * self.clearance_m),
        )
    }

    /// How far the first impact takes the centre beyond the clearance
    /// circle, m (`None`: no impact).
    pub fn impact_depth_m(&self) -> Option<f64> {
        self.first_impact_s
            .map(|_| (self.peak - 1.0).max(0.0) * self.clearance_m)
    }
}

/// Regime times in the order of [`Regime::ALL`].
pub(crate) fn regime_times(t: &touchdown_severity::RegimeTimes) -> [f64; 5] {
    Regime::ALL.map(|r| t.get(r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_impact_and_bounce_from_positions() {
        let c = 1e-4;
        let mut im = Impacts::new(c, 10_000.0);
        // Falls straight down, hits between 0.01 and 0.015 s, goes 2 %
        // deep, rebounds to 0.6 c, lands again.
        let ys = [
            0.0, -0.5, -0.9, -1.02, -0.99, -0.7, -0.6, -0.8, -0.97, -0.99,
        ];
        for (k, y) in ys.iter().enumerate() {
            im.push(k as f64 * 0.005, 0.0, y * c);
        }
        let (first, bounce) = im.finish();
        assert!((first.unwrap() - (0.01 + 0.05 / 0.12 * 0.005)).abs() < 1e-12);
        assert!((bounce.unwrap() - 0.35 * c).abs() < 1e-12);
        assert!((im.impact_depth_m().unwrap() - 0.02 * c).abs() < 1e-15);
        // Later than one window after the impact: not the first bounce.
        im.push(0.2, 0.0, 0.0);
        assert!((im.finish().1.unwrap() - 0.35 * c).abs() < 1e-12);
        // Never touched: neither.
        let mut im = Impacts::new(c, 10_000.0);
        im.push(0.0, 0.0, -0.5 * c);
        assert_eq!(im.finish(), (None, None));
        assert_eq!(im.impact_depth_m(), None);
        // Touched and stayed: no bounce.
        let mut im = Impacts::new(c, 10_000.0);
        im.push(0.0, 0.0, -c);
        im.push(0.01, 0.0, -c);
        assert_eq!(im.finish(), (Some(0.0), Some(0.0)));
    }
}
