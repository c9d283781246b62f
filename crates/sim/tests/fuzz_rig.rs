//! Property tests: random bytes, and the default rig with random keys given
//! random values of random types (or removed), parsed and validated as a
//! rig file, give a rig or a typed error with a bounded message, never a
//! panic; a rig that passes builds its rotor model without one.

mod common;

use common::default_rig_text;
use proptest::prelude::*;
use toml::{Table, Value};
use touchdown_sim::{Rig, RotorModel};

/// The longest message a rig error may have, bytes.
const MESSAGE_MAX: usize = 1000;

/// Every leaf of the default rig, as a path of keys and array indices.
fn leaves() -> Vec<Vec<Step>> {
    fn walk(v: &Value, path: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
        match v {
            Value::Table(t) => {
                out.push(path.clone());
                for (k, v) in t {
                    path.push(Step::Key(k.clone()));
                    walk(v, path, out);
                    path.pop();
                }
            }
            Value::Array(a) => {
                out.push(path.clone());
                for (i, v) in a.iter().enumerate() {
                    path.push(Step::Index(i));
                    walk(v, path, out);
                    path.pop();
                }
            }
            _ => out.push(path.clone()),
        }
    }
    let doc: Table = default_rig_text().parse().unwrap();
    let mut out = vec![];
    walk(&Value::Table(doc), &mut vec![], &mut out);
    out.retain(|p| !p.is_empty());
    out
}

#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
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
            Just(1e-12),
            Just(1e12),
            Just(200.5),
            Just(f64::NAN),
            Just(f64::INFINITY)
        ]
        .prop_map(Value::Float),
        "[ -~]{0,20}".prop_map(Value::String),
        (1usize..3000).prop_map(|n| Value::String("z".repeat(n))),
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
    match Rig::from_toml_str(text) {
        Ok(rig) => {
            // Whatever validation passed must build.
            let _ = RotorModel::from_rig(&rig);
        }
        Err(e) => {
            let m = e.to_string();
            prop_assert!(m.len() < MESSAGE_MAX, "{} bytes: {}", m.len(), &m[..300]);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..3000)) {
        check(&String::from_utf8_lossy(&bytes))?;
    }

    #[test]
    fn the_default_rig_with_random_values_never_panics(
        edits in prop::collection::vec((any::<prop::sample::Index>(), value(), 0u8..10), 1..5)
    ) {
        let paths = leaves();
        let mut doc = Value::Table(default_rig_text().parse().unwrap());
        for (at, v, how) in edits {
            let path = &paths[at.index(paths.len())];
            if how == 0 {
                // Remove the key or entry.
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
        let text = toml::to_string(&doc).unwrap_or_default();
        check(&text)?;
    }
}
