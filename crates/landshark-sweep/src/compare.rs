//! Two maps side by side, point by point: the regression of a sweep's
//! region boundaries against a stored map (a `map.parquet`, or the CSV of
//! `results/golden/`), for CI.
//!
//! Points are matched by their exact (M2/M1, L2/L1) and slip setting, so a
//! map compares with any map of the same grid, whatever split, thread count
//! or version wrote it; the label columns asked for are compared as text.

use std::collections::BTreeMap;
use std::path::Path;

use landshark_store::{column_names, read_table, ColumnKind, Field, Values};

use crate::SweepError;

/// The columns a comparison may take: the map's region labels.
pub const LABEL_COLUMNS: [&str; 3] = [
    "region_empirical",
    "region_analytic",
    "region_analytic_in_range",
];

/// Most bytes of a golden CSV that [`compare_maps`] reads (about 20 M
/// points of four columns).
pub const MAX_CSV_BYTES: u64 = 1 << 30;

/// A grid point of a map: M2/M1 and L2/L1 (their bits, so that equal means
/// the same double) and the slip setting (0 without `[slip]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct PointKey {
    mass_ratio: u64,
    length_ratio: u64,
    /// The slip setting.
    pub slip: i64,
}

impl PointKey {
    fn new(mass_ratio: f64, length_ratio: f64, slip: i64) -> Self {
        // -0.0 and 0.0 never occur (ratios are > 0); NaN neither.
        Self {
            mass_ratio: mass_ratio.to_bits(),
            length_ratio: length_ratio.to_bits(),
            slip,
        }
    }

    /// M2/M1.
    pub fn mass_ratio(&self) -> f64 {
        f64::from_bits(self.mass_ratio)
    }

    /// L2/L1.
    pub fn length_ratio(&self) -> f64 {
        f64::from_bits(self.length_ratio)
    }
}

/// A point whose label differs.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    /// The point.
    pub point: PointKey,
    /// The column.
    pub column: String,
    /// Its label in the stored map.
    pub golden: String,
    /// Its label in the new one.
    pub new: String,
}

/// What [`compare_maps`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The columns compared.
    pub columns: Vec<String>,
    /// Points in both maps.
    pub common: usize,
    /// Points of the new map only.
    pub only_new: Vec<PointKey>,
    /// Points of the stored map only.
    pub only_golden: Vec<PointKey>,
    /// The labels that differ, in point order.
    pub differences: Vec<Difference>,
}

impl Comparison {
    /// The maps agree: the same points, the same labels.
    pub fn same(&self) -> bool {
        self.only_new.is_empty() && self.only_golden.is_empty() && self.differences.is_empty()
    }
}

/// A map's points and the labels asked for.
struct Labels {
    points: BTreeMap<PointKey, Vec<String>>,
}

/// Compares the map `new` with the stored map `golden` on `columns` (each
/// one of [`LABEL_COLUMNS`]). Either may be a `map.parquet` or a CSV with a
/// header naming `mass_ratio`, `length_ratio`, optionally `slip`, and the
/// columns (what `results/golden/` holds; numbers as Rust or Python print
/// them, which read back as the same doubles).
pub fn compare_maps(
    new: &Path,
    golden: &Path,
    columns: &[String],
) -> Result<Comparison, SweepError> {
    if columns.is_empty() {
        return Err(bad(new, "no column to compare: give at least one".into()));
    }
    for c in columns {
        if !LABEL_COLUMNS.contains(&c.as_str()) {
            return Err(bad(
                new,
                format!(
                    "`{c}` cannot be compared: give one or more of {}",
                    LABEL_COLUMNS.join(", ")
                ),
            ));
        }
    }
    let (a, b) = (read_labels(new, columns)?, read_labels(golden, columns)?);
    let mut out = Comparison {
        columns: columns.to_vec(),
        common: 0,
        only_new: Vec::new(),
        only_golden: b
            .points
            .keys()
            .filter(|k| !a.points.contains_key(k))
            .copied()
            .collect(),
        differences: Vec::new(),
    };
    for (key, labels) in &a.points {
        let Some(stored) = b.points.get(key) else {
            out.only_new.push(*key);
            continue;
        };
        out.common += 1;
        for ((column, new), golden) in columns.iter().zip(labels).zip(stored) {
            if new != golden {
                out.differences.push(Difference {
                    point: *key,
                    column: column.clone(),
                    golden: golden.clone(),
                    new: new.clone(),
                });
            }
        }
    }
    Ok(out)
}

fn bad(path: &Path, reason: String) -> SweepError {
    SweepError::Compare {
        path: path.to_path_buf(),
        reason,
    }
}

fn is_csv(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
}

fn read_labels(path: &Path, columns: &[String]) -> Result<Labels, SweepError> {
    let (keys, labels) = if is_csv(path) {
        read_csv(path, columns)?
    } else {
        read_parquet(path, columns)?
    };
    let mut points = BTreeMap::new();
    for (i, key) in keys.into_iter().enumerate() {
        let row = labels.iter().map(|c| c[i].clone()).collect();
        if points.insert(key, row).is_some() {
            return Err(bad(
                path,
                format!(
                    "the point M2/M1 = {}, L2/L1 = {} (slip setting {}) is there twice: is it a map (one row per grid point)?",
                    key.mass_ratio(),
                    key.length_ratio(),
                    key.slip
                ),
            ));
        }
    }
    Ok(Labels { points })
}

type Read = (Vec<PointKey>, Vec<Vec<String>>);

fn read_parquet(path: &Path, columns: &[String]) -> Result<Read, SweepError> {
    let names = column_names(path)?;
    let has = |c: &str| names.iter().any(|n| n == c);
    for c in ["mass_ratio", "length_ratio"]
        .into_iter()
        .chain(columns.iter().map(String::as_str))
    {
        if !has(c) {
            return Err(bad(
                path,
                format!("no column `{c}`: is it a landshark map.parquet?"),
            ));
        }
    }
    let slip = has("slip");
    let mut fields = vec![
        Field::new("mass_ratio", ColumnKind::F64),
        Field::new("length_ratio", ColumnKind::F64),
    ];
    if slip {
        fields.push(Field::new("slip", ColumnKind::I64));
    }
    let label_fields: Vec<&'static str> = LABEL_COLUMNS
        .into_iter()
        .filter(|l| columns.iter().any(|c| c == l))
        .collect();
    fields.extend(label_fields.iter().map(|&l| Field::new(l, ColumnKind::Str)));
    let t = read_table(path, &fields)?;
    let column = |name: &str| t.column(name);
    let (Some(Values::F64(m)), Some(Values::F64(l))) =
        (column("mass_ratio"), column("length_ratio"))
    else {
        return Err(bad(
            path,
            "mass_ratio and length_ratio must be float64".into(),
        ));
    };
    let s: Vec<i64> = match column("slip") {
        Some(Values::I64(s)) => s.clone(),
        _ => vec![0; m.len()],
    };
    let keys = (0..m.len())
        .map(|i| PointKey::new(m[i], l[i], s[i]))
        .collect();
    let labels = columns
        .iter()
        .map(|c| match column(c) {
            Some(Values::Str(v)) => Ok(v.clone()),
            _ => Err(bad(path, format!("column `{c}` must hold text"))),
        })
        .collect::<Result<_, _>>()?;
    Ok((keys, labels))
}

fn read_csv(path: &Path, columns: &[String]) -> Result<Read, SweepError> {
    let size = std::fs::metadata(path)
        .map_err(|e| SweepError::io(path, e))?
        .len();
    if size > MAX_CSV_BYTES {
        return Err(bad(
            path,
            format!("{size} bytes, more than the {MAX_CSV_BYTES} a stored map may have"),
        ));
    }
    let text = std::fs::read_to_string(path).map_err(|e| SweepError::io(path, e))?;
    // A spreadsheet's export may start with a byte-order mark and quote
    // its fields; neither is part of a value.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let field = |f: &str| -> String {
        let f = f.trim();
        f.strip_prefix('"')
            .and_then(|f| f.strip_suffix('"'))
            .unwrap_or(f)
            .to_string()
    };
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(field)
        .collect();
    let at = |c: &str| {
        header.iter().position(|h| h == c).ok_or_else(|| {
            bad(
                path,
                format!(
                    "no column `{c}` in its header ({}); a stored map's CSV names mass_ratio, length_ratio, optionally slip, and the columns compared",
                    header.join(",")
                ),
            )
        })
    };
    let (im, il) = (at("mass_ratio")?, at("length_ratio")?);
    let is = header.iter().position(|h| h == "slip");
    let ic = columns
        .iter()
        .map(|c| at(c))
        .collect::<Result<Vec<_>, _>>()?;
    let mut keys = Vec::new();
    let mut labels = vec![Vec::new(); columns.len()];
    for (n, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let f: Vec<String> = line.split(',').map(field).collect();
        let line_no = n + 2;
        let get = |i: usize| {
            f.get(i).map(String::as_str).ok_or_else(|| {
                bad(
                    path,
                    format!(
                        "line {line_no} has {} fields, the header {}",
                        f.len(),
                        header.len()
                    ),
                )
            })
        };
        let number = |i: usize| -> Result<f64, SweepError> {
            let v = get(i)?;
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x > 0.0)
                .ok_or_else(|| bad(path, format!("line {line_no}: `{v}` is not a ratio > 0")))
        };
        let slip = match is {
            Some(i) => {
                let v = get(i)?;
                v.parse::<i64>().map_err(|_| {
                    bad(
                        path,
                        format!("line {line_no}: slip `{v}` is not a setting number"),
                    )
                })?
            }
            None => 0,
        };
        keys.push(PointKey::new(number(im)?, number(il)?, slip));
        for (out, &i) in labels.iter_mut().zip(&ic) {
            out.push(get(i)?.to_string());
        }
    }
    Ok((keys, labels))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn csv(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn csv_maps_compare_by_point_whatever_the_row_order() {
        let d = tempfile::tempdir().unwrap();
        let cols = vec!["region_empirical".to_string()];
        let golden = csv(
            d.path(),
            "g.csv",
            "mass_ratio,length_ratio,region_empirical\n0.1,0.2,increasing\n0.1,0.30000000000000004,decreasing\n",
        );
        let same = csv(
            d.path(),
            "s.csv",
            "length_ratio,region_empirical,mass_ratio\n0.30000000000000004,decreasing,0.1\n0.2,increasing,1e-1\n",
        );
        let c = compare_maps(&same, &golden, &cols).unwrap();
        assert!(c.same(), "{c:?}");
        assert_eq!(c.common, 2);
        // A spreadsheet's export: byte-order mark, quotes, CRLF.
        let excel = csv(
            d.path(),
            "x.csv",
            "\u{feff}\"mass_ratio\",\"length_ratio\",\"region_empirical\"\r\n0.1,0.2,\"increasing\"\r\n0.1,0.30000000000000004,decreasing\r\n",
        );
        assert!(compare_maps(&excel, &golden, &cols).unwrap().same());
        // 0.3 is not 0.30000000000000004: another point, not a label change.
        let moved = csv(
            d.path(),
            "m.csv",
            "mass_ratio,length_ratio,region_empirical\n0.1,0.2,decreasing\n0.1,0.3,decreasing\n",
        );
        let c = compare_maps(&moved, &golden, &cols).unwrap();
        assert_eq!((c.common, c.only_new.len(), c.only_golden.len()), (1, 1, 1));
        assert_eq!(c.differences.len(), 1);
        assert_eq!(
            (
                c.differences[0].golden.as_str(),
                c.differences[0].new.as_str()
            ),
            ("increasing", "decreasing")
        );
        assert!(!c.same());
    }

    #[test]
    fn bad_stored_maps_are_refused_by_name() {
        let d = tempfile::tempdir().unwrap();
        let cols = vec!["region_empirical".to_string()];
        let ok = csv(
            d.path(),
            "ok.csv",
            "mass_ratio,length_ratio,region_empirical\n1,1,neutral\n",
        );
        for (text, says) in [
            (
                "mass_ratio,region_empirical\n1,neutral\n",
                "no column `length_ratio`",
            ),
            (
                "mass_ratio,length_ratio,region_empirical\n1,x,neutral\n",
                "line 2: `x` is not a ratio",
            ),
            (
                "mass_ratio,length_ratio,region_empirical\n1,1\n",
                "line 2 has 2 fields",
            ),
            (
                "mass_ratio,length_ratio,region_empirical\n1,1,neutral\n1,1,neutral\n",
                "is there twice",
            ),
        ] {
            let p = csv(d.path(), "bad.csv", text);
            let e = compare_maps(&ok, &p, &cols).unwrap_err().to_string();
            assert!(e.contains(says) && e.contains("bad.csv"), "{e}");
        }
        let e = compare_maps(&ok, &ok, &["agree".to_string()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("`agree` cannot be compared"), "{e}");
    }
}
