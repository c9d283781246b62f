//! Header, column names, bearings and units.

use crate::error::{LogError, SettingError};
use std::fmt;
use std::path::Path;
use std::str::FromStr;
use touchdown_severity::{clip, list, quote};

/// Unit of a length column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LengthUnit {
    /// Metres (suffix `_m`).
    Metre,
    /// Millimetres, 1e-3 m (suffix `_mm`).
    Millimetre,
    /// Micrometres, 1e-6 m (suffix `_um`).
    Micrometre,
}

impl LengthUnit {
    /// Multiply a value in this unit by this to get metres.
    pub fn to_metres(self) -> f64 {
        match self {
            LengthUnit::Metre => 1.0,
            LengthUnit::Millimetre => 1e-3,
            LengthUnit::Micrometre => 1e-6,
        }
    }

    /// The column-name suffix (`m`, `mm`, `um`).
    pub fn suffix(self) -> &'static str {
        match self {
            LengthUnit::Metre => "m",
            LengthUnit::Millimetre => "mm",
            LengthUnit::Micrometre => "um",
        }
    }

    fn from_suffix(s: &str) -> Option<Self> {
        match s.to_ascii_lowercase().as_str() {
            "m" => Some(LengthUnit::Metre),
            "mm" => Some(LengthUnit::Millimetre),
            "um" | "µm" => Some(LengthUnit::Micrometre),
            _ => None,
        }
    }
}

impl FromStr for LengthUnit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        LengthUnit::from_suffix(s)
            .ok_or_else(|| format!("unknown length unit {}: use m, mm or um", quote(s)))
    }
}

impl fmt::Display for LengthUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.suffix())
    }
}

/// The header row: column names, trimmed, quotes and a UTF-8 byte-order mark
/// removed.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// The column names, in the log's order.
    pub names: Vec<String>,
    /// 1-based line number of the header in the file.
    pub line: u64,
}

impl Header {
    /// The header of line `line_no` (from 1), its fields split at
    /// `delimiter`, each trimmed and unquoted.
    pub fn parse(line: &str, delimiter: u8, line_no: u64) -> Header {
        let line = line.trim_start_matches('\u{feff}');
        let line = line.trim_end_matches(['\r', '\n']);
        let names = line
            .split(delimiter as char)
            .map(|f| f.trim().trim_matches('"').trim().to_string())
            .collect();
        Header {
            names,
            line: line_no,
        }
    }

    /// Index of the column called `name` (exact match first, then ignoring
    /// ASCII case).
    pub fn find(&self, name: &str) -> Option<usize> {
        self.names
            .iter()
            .position(|n| n == name)
            .or_else(|| self.names.iter().position(|n| n.eq_ignore_ascii_case(name)))
    }

    /// As [`Header::find`], else the one column named `group/name` (a TDMS
    /// channel in its group): for the columns found by their conventional
    /// name (`speed_rpm`, `amb_on`).
    pub fn find_conventional(&self, name: &str) -> Option<usize> {
        self.find(name).or_else(|| {
            let mut grouped = self.names.iter().enumerate().filter(|(_, n)| {
                n.rsplit_once('/')
                    .is_some_and(|(_, c)| c.eq_ignore_ascii_case(name))
            });
            match (grouped.next(), grouped.next()) {
                (Some((i, _)), None) => Some(i),
                _ => None,
            }
        })
    }

    /// Number of columns.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether the header has no columns.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

/// A column name with any unit suffix split off: `de_x_um` is (`de_x`, um).
pub fn split_unit(name: &str) -> (&str, Option<LengthUnit>) {
    if let Some(pos) = name.rfind('_') {
        if let Some(unit) = LengthUnit::from_suffix(&name[pos + 1..]) {
            return (&name[..pos], Some(unit));
        }
    }
    (name, None)
}

/// Where one bearing's samples are in the log, and how to turn them into
/// metres.
#[derive(Debug, Clone, PartialEq)]
pub struct BearingColumns {
    /// The bearing's name.
    pub name: String,
    /// Index (from 0) of the column of the rotor's x position.
    pub x: usize,
    /// Index (from 0) of the column of the rotor's y position.
    pub y: usize,
    /// The unit of the x column.
    pub x_unit: LengthUnit,
    /// The unit of the y column.
    pub y_unit: LengthUnit,
}

/// An explicit bearing mapping, `NAME=XCOL,YCOL`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BearingSpec {
    /// The bearing's name.
    pub name: String,
    /// The column of the rotor's x position at the bearing.
    pub x_column: String,
    /// The column of the rotor's y position at the bearing.
    pub y_column: String,
}

impl FromStr for BearingSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("bearing {} is not NAME=XCOL,YCOL", quote(s));
        let (name, cols) = s.split_once('=').ok_or_else(bad)?;
        let (x, y) = cols.split_once(',').ok_or_else(bad)?;
        let (name, x, y) = (name.trim(), x.trim(), y.trim());
        if name.is_empty() || x.is_empty() || y.is_empty() || y.contains(',') {
            return Err(bad());
        }
        Ok(BearingSpec {
            name: name.to_string(),
            x_column: x.to_string(),
            y_column: y.to_string(),
        })
    }
}

/// Finds bearings by the convention `<name>_x`, `<name>_y` (each possibly
/// with a unit suffix), in the order their x columns appear. Unsuffixed
/// columns are in `default_unit`. A pair `<name>_housing_x`,
/// `<name>_housing_y` of a bearing `<name>` found too is that bearing's
/// housing displacement ([`housing_columns`]), not a bearing. Returns the
/// bearings and notes about half-pairs that were left out.
pub fn detect_bearings(
    header: &Header,
    default_unit: LengthUnit,
) -> (Vec<BearingColumns>, Vec<String>) {
    let axis_of = |name: &str| -> Option<(String, char, LengthUnit)> {
        let (stem, unit) = split_unit(name);
        // (A name ending in a multi-byte character has no `_x` suffix, and
        // must not be split inside that character.)
        let (base, axis) = stem.split_at_checked(stem.len().checked_sub(2)?)?;
        let axis = match axis {
            "_x" | "_X" => 'x',
            "_y" | "_Y" => 'y',
            _ => return None,
        };
        (!base.is_empty()).then(|| (base.to_string(), axis, unit.unwrap_or(default_unit)))
    };
    let parsed: Vec<_> = header.names.iter().map(|n| axis_of(n)).collect();
    let mut bearings = vec![];
    let mut notes = vec![];
    for (i, p) in parsed.iter().enumerate() {
        let Some((base, 'x', xu)) = p else { continue };
        let y = parsed
            .iter()
            .position(|q| matches!(q, Some((b, 'y', _)) if b == base));
        match y {
            Some(j) => {
                let yu = parsed[j].as_ref().map(|q| q.2).unwrap_or(default_unit);
                if !bearings.iter().any(|b: &BearingColumns| &b.name == base) {
                    bearings.push(BearingColumns {
                        name: base.clone(),
                        x: i,
                        y: j,
                        x_unit: *xu,
                        y_unit: yu,
                    });
                }
            }
            None => notes.push(format!(
                "column {} has no matching {}_y column; not taken as a bearing",
                quote(&header.names[i]),
                clip(base)
            )),
        }
    }
    for (j, p) in parsed.iter().enumerate() {
        if let Some((base, 'y', _)) = p {
            if !bearings.iter().any(|b| &b.name == base) {
                notes.push(format!(
                    "column {} has no matching {}_x column; not taken as a bearing",
                    quote(&header.names[j]),
                    clip(base)
                ));
            }
        }
    }
    let names: Vec<String> = bearings.iter().map(|b| b.name.clone()).collect();
    bearings.retain(|b| {
        b.name
            .strip_suffix(HOUSING_SUFFIX)
            .is_none_or(|owner| !names.iter().any(|n| n == owner))
    });
    (bearings, notes)
}

/// What a bearing's name is followed by in its housing's columns
/// (`<name>_housing_x_m`, `<name>_housing_y_m`).
const HOUSING_SUFFIX: &str = "_housing";

/// The columns of the housing displacement of bearing `name`:
/// `<name>_housing_x`, `<name>_housing_y` (each possibly with a unit suffix
/// `_m`, `_mm`, `_um`, else in `default_unit`), as a [`BearingColumns`]
/// named after the bearing; `Err` with the two column names looked for
/// (without a unit suffix) when the log has not both.
pub fn housing_columns(
    header: &Header,
    name: &str,
    default_unit: LengthUnit,
) -> Result<BearingColumns, [String; 2]> {
    let want = [
        format!("{name}{HOUSING_SUFFIX}_x"),
        format!("{name}{HOUSING_SUFFIX}_y"),
    ];
    let find = |stem: &str| {
        header.names.iter().enumerate().find_map(|(i, n)| {
            let (s, unit) = split_unit(n.trim());
            (s == stem).then_some((i, unit.unwrap_or(default_unit)))
        })
    };
    match (find(&want[0]), find(&want[1])) {
        (Some((x, x_unit)), Some((y, y_unit))) => Ok(BearingColumns {
            name: name.to_string(),
            x,
            y,
            x_unit,
            y_unit,
        }),
        _ => Err(want),
    }
}

/// Resolves explicit bearing mappings against the header.
pub fn resolve_bearings(
    path: &Path,
    header: &Header,
    specs: &[BearingSpec],
    default_unit: LengthUnit,
) -> Result<Vec<BearingColumns>, LogError> {
    let column = |bearing: &str, col: &str| -> Result<(usize, LengthUnit), LogError> {
        let i = header.find(col).ok_or_else(|| LogError::Header {
            path: path.to_path_buf(),
            line: header.line,
            message: format!(
                "bearing {}: no column named {} (columns: {})",
                clip(bearing),
                quote(col),
                list(header.names.iter().map(String::as_str))
            ),
        })?;
        Ok((i, split_unit(&header.names[i]).1.unwrap_or(default_unit)))
    };
    let mut out: Vec<BearingColumns> = vec![];
    for spec in specs {
        if out.iter().any(|b| b.name == spec.name) {
            return Err(SettingError::BearingTwice {
                name: spec.name.clone(),
            }
            .into());
        }
        let (x, x_unit) = column(&spec.name, &spec.x_column)?;
        let (y, y_unit) = column(&spec.name, &spec.y_column)?;
        out.push(BearingColumns {
            name: spec.name.clone(),
            x,
            y,
            x_unit,
            y_unit,
        });
    }
    Ok(out)
}

/// Unit of a time column from its suffix: `_s` (or none), `_ms`, `_us`.
pub fn time_scale(name: &str) -> f64 {
    match name.rsplit_once('_').map(|(_, s)| s.to_ascii_lowercase()) {
        Some(s) if s == "ms" => 1e-3,
        Some(s) if s == "us" || s == "µs" => 1e-6,
        _ => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(s: &str) -> Header {
        Header::parse(s, b',', 1)
    }

    #[test]
    fn detects_bearings_with_units_in_any_order() {
        let h = header("\u{feff}\"t\",nde_y_mm,speed_rpm,de_x_um, de_y_um ,nde_x,temp_x\r\n");
        let (b, notes) = detect_bearings(&h, LengthUnit::Metre);
        assert_eq!(b.len(), 2);
        assert_eq!(b[0].name, "de");
        assert_eq!((b[0].x, b[0].y), (3, 4));
        assert_eq!(
            (b[0].x_unit, b[0].y_unit),
            (LengthUnit::Micrometre, LengthUnit::Micrometre)
        );
        assert_eq!(b[1].name, "nde");
        assert_eq!((b[1].x, b[1].y), (5, 1));
        assert_eq!(
            (b[1].x_unit, b[1].y_unit),
            (LengthUnit::Metre, LengthUnit::Millimetre)
        );
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert!(notes[0].contains("temp_x"));
        assert_eq!(h.find("t"), Some(0));
    }

    #[test]
    fn a_bearings_housing_columns_are_not_a_bearing() {
        let h = header("t,de_x,de_y,de_housing_x_m,de_housing_y_m,rig_housing_x,rig_housing_y\n");
        let (b, notes) = detect_bearings(&h, LengthUnit::Metre);
        let names: Vec<&str> = b.iter().map(|b| b.name.as_str()).collect();
        // `rig` is no bearing of the log, so its pair is a bearing.
        assert_eq!(names, ["de", "rig_housing"]);
        assert!(notes.is_empty(), "{notes:?}");
        let hc = housing_columns(&h, "de", LengthUnit::Millimetre).unwrap();
        assert_eq!((hc.x, hc.y), (3, 4));
        assert_eq!(
            (hc.x_unit, hc.y_unit),
            (LengthUnit::Metre, LengthUnit::Metre)
        );
        assert_eq!(
            housing_columns(&h, "nde", LengthUnit::Metre).unwrap_err(),
            ["nde_housing_x".to_string(), "nde_housing_y".to_string()]
        );
    }

    #[test]
    fn explicit_bearings() {
        let h = header("time,A1,A2,B1,B2");
        let specs: Vec<BearingSpec> = vec![
            "left=A1,A2".parse().unwrap(),
            "right=B1,B2".parse().unwrap(),
        ];
        let b = resolve_bearings(Path::new("f.csv"), &h, &specs, LengthUnit::Micrometre).unwrap();
        assert_eq!(b[1].x, 3);
        assert_eq!(b[1].x_unit, LengthUnit::Micrometre);
        let bad: BearingSpec = "left=A1,Q".parse().unwrap();
        let e = resolve_bearings(Path::new("f.csv"), &h, &[bad], LengthUnit::Metre).unwrap_err();
        assert!(e.to_string().contains("\"Q\""), "{e}");
        assert!("x=a".parse::<BearingSpec>().is_err());
        assert!("=a,b".parse::<BearingSpec>().is_err());
    }

    #[test]
    fn time_units() {
        assert_eq!(time_scale("t"), 1.0);
        assert_eq!(time_scale("time_ms"), 1e-3);
        assert_eq!(time_scale("t_us"), 1e-6);
    }
}
