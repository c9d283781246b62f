//! A drop's figures as one JSON object: what `touchdown simulate --json`
//! prints and the Python module returns.

use crate::drop::DropSummary;
use serde_json::{json, Value};

impl DropSummary {
    /// The summary as one JSON object (docs/simulate.md): per bearing
    /// `name`, `clearance_m`, `vval`, `vvala`, `vval_sliding_max` (1/s; a
    /// figure that does not exist is null), `first_contact_s`,
    /// `max_penetration_m`, `max_normal_force_n`, `regimes`,
    /// `speed_match_s`, `final_race_speed_rpm`; then `final_speed_rpm`,
    /// `switch_off`, `delevitation_s`, `delevitation_speed_rpm`, `fs_hz`,
    /// `event_samples`.
    pub fn to_json(&self) -> Value {
        let s = self;
        let opt = |v: Option<f64>| v.map_or(Value::Null, |v| json!(v));
        let bearings: Vec<Value> = s
            .bearings
            .iter()
            .map(|b| {
                json!({
                    "name": b.name,
                    "clearance_m": b.clearance_m,
                    "vval": opt(b.vval),
                    "vvala": opt(b.vvala),
                    "vval_sliding_max": b.vval_sliding_max,
                    "first_contact_s": opt(b.first_contact_s),
                    "max_penetration_m": b.max_penetration_m,
                    "max_normal_force_n": b.max_normal_force_n,
                    "regimes": b.regimes.record(),
                    "speed_match_s": opt(b.speed_match_s),
                    "final_race_speed_rpm": b.final_race_speed_rpm,
                })
            })
            .collect();
        let switch_off = s.switch_off.as_ref().map_or(Value::Null, |o| {
            json!({
                "t_s": o.t_s,
                "target_angle_deg": opt(o.target_angle_deg),
                "centre_of_mass_angle_deg": opt(o.centre_of_mass_angle_deg),
                "centre_of_mass_radius_m": o.centre_of_mass_radius_m,
            })
        });
        json!({
            "bearings": bearings,
            "final_speed_rpm": s.final_speed_rpm,
            "switch_off": switch_off,
            "delevitation_s": s.delevitation_s,
            "delevitation_speed_rpm": s.delevitation_speed_rpm,
            "fs_hz": s.fs_hz,
            "event_samples": s.event_samples,
        })
    }
}
