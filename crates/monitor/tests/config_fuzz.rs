//! Property tests of the monitor's configuration parser: random bytes, and
//! the shipped `configs/monitor.toml` with random keys given random values
//! of random types (or removed), give a configuration or a typed error
//! with a bounded message, never a panic.

use proptest::prelude::*;
use std::path::Path;
use toml::{Table, Value};
use touchdown_monitor::MonitorConfig;

/// The longest message a configuration error may have here, bytes (the
/// inputs' strings and lines are at most a few hundred bytes).
const MESSAGE_MAX: usize = 2000;

fn shipped() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/monitor.toml"
    ))
    .unwrap()
}

#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

/// Every table, array and leaf of the shipped configuration.
fn leaves() -> Vec<Vec<Step>> {
    fn walk(v: &Value, path: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
        out.push(path.clone());
        match v {
            Value::Table(t) => {
                for (k, v) in t {
                    path.push(Step::Key(k.clone()));
                    walk(v, path, out);
                    path.pop();
                }
            }
            Value::Array(a) => {
                for (i, v) in a.iter().enumerate() {
                    path.push(Step::Index(i));
                    walk(v, path, out);
                    path.pop();
                }
            }
            _ => {}
        }
    }
    let doc: Table = shipped().parse().unwrap();
    let mut out = vec![];
    walk(&Value::Table(doc), &mut vec![], &mut out);
    out.retain(|p| !p.is_empty());
    out
}

fn slot<'a>(v: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    let mut v = v;
    for s in path {
        v = match (s, v) {
            (Step::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (Step::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(v)
}

fn value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        any::<i64>().prop_map(Value::Integer),
        prop_oneof![
            any::<f64>(),
            Just(0.0),
            Just(-1.0),
            Just(1e300),
            Just(f64::NAN),
            Just(f64::INFINITY)
        ]
        .prop_map(Value::Float),
        "[ -~]{0,40}".prop_map(Value::String),
        prop::sample::select(vec![
            "amb-off",
            "alert",
            "busy-poll",
            "block",
            "json",
            "text"
        ])
        .prop_map(|s| Value::String(s.into())),
        any::<bool>().prop_map(Value::Boolean),
    ];
    leaf.prop_recursive(2, 8, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            prop::collection::btree_map("[a-z_]{1,12}", inner, 0..3)
                .prop_map(|m| Value::Table(m.into_iter().collect())),
        ]
    })
}

fn check(text: &str) -> Result<(), TestCaseError> {
    if let Err(e) = MonitorConfig::from_toml(text, Path::new("monitor.toml")) {
        let m = e.to_string();
        prop_assert!(m.len() < MESSAGE_MAX, "{} bytes: {}", m.len(), &m[..300]);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(
        lines in prop::collection::vec(prop::collection::vec(any::<u8>(), 0..200), 0..10)
    ) {
        let bytes = lines.join(&b'\n');
        check(&String::from_utf8_lossy(&bytes))?;
    }

    #[test]
    fn the_shipped_config_with_random_values_never_panics(
        edits in prop::collection::vec((any::<prop::sample::Index>(), value(), 0u8..8), 1..5)
    ) {
        let paths = leaves();
        let mut doc = Value::Table(shipped().parse().unwrap());
        for (at, v, how) in edits {
            let path = &paths[at.index(paths.len())];
            if how == 0 {
                let (last, parent) = path.split_last().unwrap();
                match (last, slot(&mut doc, parent)) {
                    (Step::Key(k), Some(Value::Table(t))) => { t.remove(k); }
                    (Step::Index(i), Some(Value::Array(a))) if *i < a.len() => { a.remove(*i); }
                    _ => {}
                }
            } else if let Some(s) = slot(&mut doc, path) {
                *s = v;
            }
        }
        check(&toml::to_string(&doc).unwrap_or_default())?;
    }
}

/// Found by the property tests: the configuration parser passed the TOML
/// parser's own rendering of an error (which repeats the whole offending
/// line and pads a caret under it) and serde's message (which repeats a
/// whole wrong-typed string) into its message, so a 1 MB line made a
/// message of megabytes. It now gives the line and column and clips the
/// parser's message (`touchdown_severity::quote`).
#[test]
fn a_huge_line_or_value_is_quoted_bounded() {
    let long = "q".repeat(1 << 20);
    for text in [
        format!("fs_hz = 1{long}\n"),
        shipped().replacen("fs_hz = ", &format!("fs_hz = \"{long}\" #"), 1),
    ] {
        let m = MonitorConfig::from_toml(&text, Path::new("monitor.toml"))
            .unwrap_err()
            .to_string();
        assert!(m.len() < MESSAGE_MAX, "{} bytes", m.len());
    }
}
