//! Changing a rig by key path: `touchdown simulate --set KEY=VALUE` and the
//! axes of parametric studies.
//!
//! A key path names a value in the rig's TOML: dotted table keys, and for
//! arrays of tables a selector in brackets:
//!
//! * `fs_hz`, `drive.speed_rpm`: plain keys;
//! * `disks[2].mass_kg`: the third disk (0-based index);
//! * `backup_bearings[bb_left].radial_clearance_m`: the element whose `name`
//!   is `bb_left`;
//! * `backup_bearings[*].radial_clearance_m`, or `backup_bearings.radial_clearance_m`:
//!   every element at once.
//!
//! An array of tables (a surface's harmonics) is replaced whole by an array
//! of inline tables, `backup_bearings[*].surface=[{order=1, amplitude_m=5e-6,
//! phase_deg=0}]`, or its entries set one by one,
//! `sensors[0].surface[0].amplitude_m=2e-6`; a table by an inline table,
//! `backup_bearings[*].contact={law = "linear", stiffness_n_m = 1e8}` (to
//! switch a backup bearing's contact law with its own keys).
//!
//! The value is TOML (`1e7`, `true`, `"hertz"`, `[1, 2]`); a bare word that
//! is not TOML is taken as a string. The changed document then goes through
//! the same parsing and validation as a rig file, so an unknown key, a wrong
//! type or an impossible value is refused with the key's path.

use crate::rig::{Rig, RigError};
use toml::{Table, Value};
use touchdown_severity::{clip, list, quote};

/// A key path that cannot be applied, or a `KEY=VALUE` that is not one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OverrideError {
    /// An override without `=` (the text given): the caller names where it
    /// came from.
    #[error("expected KEY=VALUE")]
    NotKeyValue(String),
    /// A key path that does not lead to a value of the rig, or a value
    /// that does not fit there.
    #[error("{}: {reason}", clip(path))]
    Path {
        /// The key path.
        path: String,
        /// Why it cannot be applied.
        reason: String,
    },
}

/// One segment of a path: a key, and the selector for an array of tables.
#[derive(Debug, Clone, PartialEq)]
enum Selector {
    None,
    All,
    Index(usize),
    Name(String),
}

fn parse_path(path: &str) -> Result<Vec<(String, Selector)>, OverrideError> {
    let bad = |reason: &str| OverrideError::Path {
        path: path.to_string(),
        reason: reason.to_string(),
    };
    if path.is_empty() {
        return Err(bad("empty key path"));
    }
    path.split('.')
        .map(|seg| {
            let (key, sel) = match seg.find('[') {
                None => (seg, Selector::None),
                Some(i) => {
                    let inner = seg[i + 1..]
                        .strip_suffix(']')
                        .ok_or_else(|| bad("a selector is [INDEX], [NAME] or [*]"))?;
                    let sel = if inner == "*" {
                        Selector::All
                    } else if let Ok(k) = inner.parse::<usize>() {
                        Selector::Index(k)
                    } else if !inner.is_empty() {
                        Selector::Name(inner.to_string())
                    } else {
                        return Err(bad("empty selector []"));
                    };
                    (&seg[..i], sel)
                }
            };
            if key.is_empty() {
                return Err(bad("empty key in the path"));
            }
            Ok((key.to_string(), sel))
        })
        .collect()
}

/// Splits `KEY=VALUE` and parses the value as TOML (a bare word that is not
/// TOML becomes a string).
pub fn parse_set(arg: &str) -> Result<(String, Value), OverrideError> {
    let (key, value) = arg
        .split_once('=')
        .ok_or_else(|| OverrideError::NotKeyValue(arg.to_string()))?;
    let (key, value) = (key.trim(), value.trim());
    if key.is_empty() || value.is_empty() {
        return Err(OverrideError::NotKeyValue(arg.to_string()));
    }
    Ok((key.to_string(), parse_value(value)))
}

/// A TOML value from text; a bare word that is not TOML is a string.
pub fn parse_value(text: &str) -> Value {
    format!("v = {text}")
        .parse::<Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(text.to_string()))
}

/// Sets `value` at `path` in `doc`; returns how many places were set (more
/// than one for `[*]`). A missing final key is added (optional keys may be
/// absent from a file); missing tables, indices and names are errors.
pub fn apply(doc: &mut Table, path: &str, value: &Value) -> Result<usize, OverrideError> {
    let segments = parse_path(path)?;
    let err = |reason: String| OverrideError::Path {
        path: path.to_string(),
        reason,
    };
    set_in(doc, &segments, value, &err)
}

fn set_in(
    table: &mut Table,
    segments: &[(String, Selector)],
    value: &Value,
    err: &dyn Fn(String) -> OverrideError,
) -> Result<usize, OverrideError> {
    let ((key, sel), rest) = segments
        .split_first()
        .ok_or_else(|| err("empty key path".into()))?;
    if rest.is_empty() && *sel == Selector::None {
        if let Some(old) = table.get(key) {
            let old_is_table = old.is_table()
                || old
                    .as_array()
                    .is_some_and(|a| a.iter().any(Value::is_table));
            let same_shape =
                old.is_table() == value.is_table() && old.is_array() == value.is_array();
            if old_is_table && !same_shape {
                return Err(err(format!(
                    "{key} is a table, not a value (replace it whole with an inline table: {key}={{key = value, ...}})"
                )));
            }
        }
        table.insert(key.clone(), value.clone());
        return Ok(1);
    }
    if !table.contains_key(key) {
        return Err(err(format!(
            "no key {} here (keys: {})",
            quote(key),
            keys_of(table)
        )));
    }
    let child = table
        .get_mut(key)
        .ok_or_else(|| err(format!("no key {}", quote(key))))?;
    match (child, sel) {
        (Value::Table(t), Selector::None) => set_in(t, rest, value, err),
        (Value::Table(_), _) => Err(err(format!("{key} is a table, not an array: no selector"))),
        (Value::Array(items), sel) => {
            let mut targets: Vec<&mut Table> = Vec::new();
            match sel {
                Selector::None | Selector::All => {
                    targets.extend(items.iter_mut().filter_map(Value::as_table_mut));
                }
                Selector::Index(i) => {
                    let n = items.len();
                    let t = items
                        .get_mut(*i)
                        .and_then(Value::as_table_mut)
                        .ok_or_else(|| err(format!("{key}[{i}]: there are {n} entries")))?;
                    targets.push(t);
                }
                Selector::Name(name) => {
                    let t = items
                        .iter_mut()
                        .filter_map(Value::as_table_mut)
                        .find(|t| t.get("name").and_then(Value::as_str) == Some(name.as_str()))
                        .ok_or_else(|| {
                            err(format!("{}: no entry named {}", clip(key), quote(name)))
                        })?;
                    targets.push(t);
                }
            }
            if targets.is_empty() {
                return Err(err(format!("{key} has no entries")));
            }
            if rest.is_empty() {
                return Err(err(format!("{key}[..] is a table: name a key inside it")));
            }
            let mut n = 0;
            for t in targets {
                n += set_in(t, rest, value, err)?;
            }
            Ok(n)
        }
        (_, _) => Err(err(format!("{key} is a value, not a table"))),
    }
}

fn keys_of(t: &Table) -> String {
    list(t.keys().map(String::as_str))
}

/// Parses rig TOML, applies `overrides` in order, then parses and validates
/// the result like a rig file.
pub fn rig_with_overrides(text: &str, overrides: &[(String, Value)]) -> Result<Rig, RigError> {
    if overrides.is_empty() {
        return Rig::from_toml_str(text);
    }
    let mut doc: Table = text
        .parse()
        .map_err(|e: toml::de::Error| RigError::Toml(crate::rig::toml_error_text(text, &e)))?;
    for (path, value) in overrides {
        apply(&mut doc, path, value).map_err(|e| match e {
            OverrideError::Path { path, reason } => RigError::Shape { key: path, reason },
            other => RigError::Shape {
                key: String::new(),
                reason: other.to_string(),
            },
        })?;
    }
    // Through text, so that parsing (and its error paths) is exactly a rig
    // file's.
    let text = toml::to_string(&doc).map_err(|e| RigError::Shape {
        key: String::new(),
        reason: e.to_string(),
    })?;
    Rig::from_toml_str(&text).map_err(|e| match e {
        // Switching a tagged table's kind (`contact.law`) keeps the old
        // kind's keys, which the new one refuses: say how to do it.
        RigError::Shape { key, reason }
            if reason.contains("unknown field")
                && overrides
                    .iter()
                    .any(|(p, _)| p.ends_with(".law") && p.contains(&key_tail(&key))) =>
        {
            RigError::Shape {
                reason: format!(
                    "{reason} (the other law's keys are still there: to switch the law, replace the whole table, e.g. {}={{law = \"linear\", stiffness_n_m = 1e8, damping_n_s_m = 500}})",
                    table_path_of(overrides, &key)
                ),
                key,
            }
        }
        other => other,
    })
}

/// The last key of a path, without its selector: `contact` of
/// `backup_bearings[0].contact`.
fn key_tail(key: &str) -> String {
    let last = key.rsplit('.').next().unwrap_or(key);
    last.split('[').next().unwrap_or(last).to_string()
}

/// The table path of the `.law` override that touched `key`'s table.
fn table_path_of(overrides: &[(String, Value)], key: &str) -> String {
    overrides
        .iter()
        .find(|(p, _)| p.ends_with(".law") && p.contains(&key_tail(key)))
        .and_then(|(p, _)| p.strip_suffix(".law"))
        .unwrap_or(key)
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    const DEFAULT: &str = include_str!("../../../configs/rigs/default.toml");

    fn set(path: &str, v: &str) -> Result<Rig, RigError> {
        rig_with_overrides(DEFAULT, &[(path.to_string(), parse_value(v))])
    }

    #[test]
    fn values_land_where_the_path_says() {
        let r = set("backup_bearings[bb_right].radial_clearance_m", "3e-4").unwrap();
        assert_eq!(r.backup_bearings[1].radial_clearance_m, 3e-4);
        assert_eq!(r.backup_bearings[0].radial_clearance_m, 0.25e-3);
        let r = set("backup_bearings[*].radial_clearance_m", "2e-4").unwrap();
        assert!(r
            .backup_bearings
            .iter()
            .all(|b| b.radial_clearance_m == 2e-4));
        let r = set("backup_bearings.radial_clearance_m", "2.2e-4").unwrap();
        assert!(r
            .backup_bearings
            .iter()
            .all(|b| b.radial_clearance_m == 2.2e-4));
        let r = set("disks[2].mass_kg", "3.5").unwrap();
        assert_eq!(r.disks[2].mass_kg, 3.5);
        let r = set("fs_hz", "20000").unwrap();
        assert_eq!(r.fs_hz, 20_000.0);
        let r = set("brake.torque_n_m", "0.5").unwrap();
        assert_eq!(r.brake.torque_n_m, 0.5);
        let r = set(
            "backup_bearings[*].surface",
            "[{order = 1, amplitude_m = 5e-6, phase_deg = 30.0}, {order = 3, amplitude_m = 1e-6}]",
        )
        .unwrap();
        for b in &r.backup_bearings {
            assert_eq!(b.surface.len(), 2);
            assert_eq!(b.surface[0].amplitude_m, 5e-6);
            assert_eq!(b.surface[1].order, 3);
            assert_eq!(b.surface[1].phase_deg, 0.0);
        }
        let r = set(
            "sensors[sensor_left].surface",
            "[{order = 1, amplitude_m = 2e-6}]",
        )
        .unwrap();
        assert_eq!(r.sensors[0].surface[0].amplitude_m, 2e-6);
        assert!(r.sensors[1].surface.is_empty());
        // Entry by entry, once the array exists.
        let text = toml::to_string(&{
            let mut doc: Table = DEFAULT.parse().unwrap();
            apply(
                &mut doc,
                "sensors[*].surface",
                &parse_value("[{order = 2, amplitude_m = 1e-6}]"),
            )
            .unwrap();
            doc
        })
        .unwrap();
        let r = rig_with_overrides(
            &text,
            &[(
                "sensors[1].surface[0].amplitude_m".into(),
                parse_value("4e-6"),
            )],
        )
        .unwrap();
        assert_eq!(r.sensors[1].surface[0].amplitude_m, 4e-6);
        assert_eq!(r.sensors[0].surface[0].amplitude_m, 1e-6);
    }

    #[test]
    fn a_whole_table_replaces_a_table_to_switch_the_contact_law() {
        use crate::contact::NormalForceLaw;
        let r = set(
            "backup_bearings[*].contact",
            r#"{law = "linear", stiffness_n_m = 1e8, damping_n_s_m = 500.0}"#,
        )
        .unwrap();
        for b in &r.backup_bearings {
            assert_eq!(
                b.contact.law(),
                NormalForceLaw::Linear {
                    stiffness: 1e8,
                    damping: 500.0
                }
            );
        }
        // A value cannot replace a table, nor a table a value.
        let e = set("backup_bearings[0].contact", "3.0").unwrap_err();
        assert!(e.to_string().contains("inline table"), "{e}");
        assert!(set("fs_hz", "{a = 1}").is_err());
        // Switching the law key alone names the fix.
        let e = set("backup_bearings[*].contact.law", "\"hertz\"").unwrap_err();
        let e = e.to_string();
        assert!(
            e.contains("unknown field") && e.contains("e.g. backup_bearings[*].contact={law"),
            "{e}"
        );
    }

    #[test]
    fn bad_paths_and_values_name_the_key() {
        let msg = |r: Result<Rig, RigError>| r.expect_err("must be refused").to_string();
        let m = msg(set("disks[2].mass_kg", "-1"));
        assert!(m.contains("disks[2].mass_kg"), "{m}");
        let m = msg(set("disks[7].mass_kg", "1"));
        assert!(m.contains("disks[7]") && m.contains("entries"), "{m}");
        let m = msg(set("backup_bearings[nope].z_m", "0.1"));
        assert!(m.contains("no entry named \"nope\""), "{m}");
        let m = msg(set("disks[0].colour", "1"));
        assert!(m.contains("colour"), "{m}");
        let m = msg(set("disks[0].mass_kg", "heavy"));
        assert!(m.contains("mass_kg"), "{m}");
        let m = msg(set("brake.torque_n_m", "-0.1"));
        assert!(m.contains("brake.torque_n_m"), "{m}");
        let m = msg(set("brake.ramp_s", "nan"));
        assert!(m.contains("brake.ramp_s"), "{m}");
        let m = msg(set(
            "backup_bearings[1].surface",
            "[{order = 1, amplitude_m = -1e-6}]",
        ));
        assert!(
            m.contains("backup_bearings[1].surface[0].amplitude_m"),
            "{m}"
        );
        let m = msg(set(
            "backup_bearings[0].surface",
            "[{order = 1, amplitude_m = 3e-4}]",
        ));
        assert!(
            m.contains("backup_bearings[0].surface") && m.contains("radial_clearance_m"),
            "{m}"
        );
        let m = msg(set(
            "sensors[0].surface",
            "[{order = 0, amplitude_m = 1e-6}]",
        ));
        assert!(m.contains("sensors[0].surface[0].order"), "{m}");
        let m = msg(set(
            "sensors[0].surface",
            "[{order = -1, amplitude_m = 1e-6}]",
        ));
        assert!(m.contains("order"), "{m}");
        let m = msg(set(
            "sensors[0].surface",
            "[{order = 1, amplitude_m = 1e-6, phase_deg = inf}]",
        ));
        assert!(m.contains("sensors[0].surface[0].phase_deg"), "{m}");
        let m = msg(set("sensors[0].surface", "[{order = 1, amplitude_um = 1}]"));
        assert!(m.contains("amplitude_um"), "{m}");
        let m = msg(set("nothing.here", "1"));
        assert!(m.contains("no key \"nothing\""), "{m}");
        assert!(parse_set("novalue").is_err());
        assert!(parse_set("=1").is_err());
        assert_eq!(
            parse_set("a.b = 3").unwrap(),
            ("a.b".into(), Value::Integer(3))
        );
        assert_eq!(parse_value("hertz"), Value::String("hertz".into()));
    }
}
