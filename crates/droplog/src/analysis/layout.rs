//! The column layout of a log: which columns are the bearings, the time,
//! the speed and the AMB state.

use super::AnalyzeOptions;
use crate::columns::{detect_bearings, resolve_bearings, time_scale, BearingColumns};
use crate::error::{LogError, SettingError};
use crate::reader::LogSource;
use touchdown_severity::{clip, list, quote};

/// Where a log's figures are: the columns the options map to bearings,
/// time, speed and AMB state ([`layout`]), checked as `analyze` checks them.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The backup bearings' position columns, in the log's order.
    pub bearings: Vec<BearingColumns>,
    /// Clearance per bearing, m.
    pub clearances: Vec<f64>,
    /// The time column and the factor to seconds.
    pub t_col: Option<(usize, f64)>,
    /// The rotor-speed column (`speed_rpm`), rpm.
    pub speed_col: Option<usize>,
    /// The AMB-state column (1 = levitated, 0 = off).
    pub amb_col: Option<usize>,
    /// Notes on columns not taken.
    pub notes: Vec<String>,
}

/// The column layout of the log `src` under `opts` (the mapping of
/// `analyze`: explicitly named bearing columns or the `<name>_x`/`<name>_y` pairs,
/// units, the time and AMB-state columns), or what is wrong with it.
pub fn layout(src: &LogSource, opts: &AnalyzeOptions) -> Result<Layout, LogError> {
    let path = &src.path;
    let header = &src.header;
    let header_err = |message: String| LogError::Header {
        path: path.clone(),
        line: header.line,
        message,
    };
    // A header that is one field holding `;` or a tab: a log of another
    // delimiter, whose every line reads as one column.
    if header.names.len() == 1 && src.format.is_text() {
        let name = header.names[0].as_bytes();
        if let Some(found) = [b';', b'\t']
            .into_iter()
            .find(|&d| d != src.delimiter && name.contains(&d))
        {
            return Err(SettingError::Delimiter {
                path: path.clone(),
                line: header.line,
                used: src.delimiter,
                found,
            }
            .into());
        }
    }
    let t_col = match &opts.time_column {
        Some(name) => {
            let i = header.find(name).ok_or_else(|| {
                header_err(format!(
                    "no time column named {} (columns: {})",
                    quote(name),
                    list(header.names.iter().map(String::as_str))
                ))
            })?;
            Some((i, time_scale(&header.names[i])))
        }
        // `t`, else the column the format names as its time (in s).
        None => header.find("t").or(src.time_hint).map(|i| (i, 1.0)),
    };
    if t_col.is_none() && opts.fs_hz.is_none() {
        return Err(SettingError::NoTimeBase {
            path: path.clone(),
            line: header.line,
        }
        .into());
    }
    let (bearings, notes) = if opts.bearings.is_empty() {
        let (b, notes) = detect_bearings(header, opts.length_unit);
        // A lone <name>_x or <name>_y is a missing column, not a detail.
        if let Some(n) = notes.first() {
            return Err(SettingError::LoneColumn {
                path: path.clone(),
                line: header.line,
                note: n.clone(),
            }
            .into());
        }
        if b.is_empty() {
            return Err(SettingError::NoBearingColumns {
                path: path.clone(),
                line: header.line,
                columns: header.names.clone(),
            }
            .into());
        }
        (b, notes)
    } else {
        (
            resolve_bearings(path, header, &opts.bearings, opts.length_unit)?,
            vec![],
        )
    };
    // Every column used must be unambiguous.
    let mut used: Vec<(usize, &str)> = vec![];
    if let Some((c, _)) = t_col {
        used.push((c, "the time column"));
    }
    for b in &bearings {
        if b.x == b.y {
            return Err(header_err(format!(
                "bearing {}: x and y are the same column {}",
                clip(&b.name),
                quote(&header.names[b.x])
            )));
        }
        used.push((b.x, "a position column"));
        used.push((b.y, "a position column"));
    }
    for (i, (c, what)) in used.iter().enumerate() {
        if let Some((_, other)) = used[..i].iter().find(|(d, _)| d == c) {
            return Err(header_err(format!(
                "column {} would be both {other} and {what}",
                quote(&header.names[*c])
            )));
        }
    }
    for (c, what) in &used {
        let name = &header.names[*c];
        let same: Vec<usize> = header
            .names
            .iter()
            .enumerate()
            .filter(|(_, n)| n.eq_ignore_ascii_case(name))
            .map(|(i, _)| i + 1)
            .collect();
        if same.len() > 1 {
            return Err(header_err(format!(
                "{what}, {}, is ambiguous: columns {} have that name",
                quote(name),
                same.iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(" and ")
            )));
        }
    }
    for (name, _) in &opts.clearances.per_bearing_m {
        if !bearings.iter().any(|b| b.name.eq_ignore_ascii_case(name)) {
            return Err(SettingError::ClearanceForNoBearing {
                bearing: name.clone(),
                bearings: bearings.iter().map(|b| b.name.clone()).collect(),
            }
            .into());
        }
    }
    let clearances = bearings
        .iter()
        .map(|b| {
            opts.clearances.for_bearing(&b.name).ok_or_else(|| {
                LogError::from(SettingError::NoClearance {
                    bearing: b.name.clone(),
                })
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let amb_col = match &opts.amb_column {
        Some(name) => Some(header.find(name).ok_or_else(|| {
            header_err(format!(
                "no AMB-state column named {} (columns: {})",
                quote(name),
                list(header.names.iter().map(String::as_str))
            ))
        })?),
        None => header.find_conventional("amb_on"),
    };
    if opts.start_at_delevitation && amb_col.is_none() {
        return Err(SettingError::NoAmbColumn {
            path: path.clone(),
            line: header.line,
        }
        .into());
    }
    if opts.start_at_delevitation && opts.start_s.is_some() {
        return Err(SettingError::StartTwice.into());
    }
    Ok(Layout {
        bearings,
        clearances,
        t_col,
        speed_col: header.find_conventional("speed_rpm"),
        amb_col,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Setting;

    /// A `;`-delimited log read with commas: the header is one field, and
    /// the error is about the delimiter, in the library's words.
    #[test]
    fn a_header_of_one_field_with_semicolons_is_a_delimiter_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("semi.csv");
        std::fs::write(&p, "t;a_x;a_y\n0;0;0\n0.0001;1e-6;0\n").unwrap();
        let src = LogSource::open(&p, b',').unwrap();
        let opts = AnalyzeOptions::default();
        let e = layout(&src, &opts).unwrap_err();
        let LogError::Setting(s) = &e else {
            panic!("{e}")
        };
        assert_eq!(s.setting(), Setting::Delimiter);
        let text = e.to_string();
        assert!(
            text.ends_with(
                "line 1 (header): the header is a single field with `;` in it: \
                 the fields are not delimited by `,`; give `;` as the delimiter"
            ),
            "{text}"
        );
    }
}
