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

/// The columns of a slip map that name a point's slip setting by its
/// values (what `[slip]` gave it), so that maps whose settings come in
/// another order still match setting by setting.
pub const SLIP_COLUMNS: [&str; 10] = [
    "slip_model",
    "surface",
    "a1",
    "a2",
    "B",
    "C",
    "D",
    "E",
    "g",
    "v_eps",
];

/// A grid point of a map: M2/M1 and L2/L1 (their bits, so that equal means
/// the same double) and its slip setting, by its values (empty for a map
/// without `[slip]`).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct PointKey {
    mass_ratio: u64,
    length_ratio: u64,
    /// The slip setting, e.g. `pacejka surface=ice B=4.0 ...`; empty
    /// without slip.
    pub slip: String,
}

impl PointKey {
    fn new(mass_ratio: f64, length_ratio: f64, slip: String) -> Self {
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

impl std::fmt::Display for PointKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use landshark_dynamics::Num;
        write!(
            f,
            "M2/M1 = {}, L2/L1 = {}",
            Num(self.mass_ratio()),
            Num(self.length_ratio())
        )?;
        if !self.slip.is_empty() {
            write!(f, ", slip {}", self.slip)?;
        }
        Ok(())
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

/// How a map names its points' slip settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SlipNames {
    /// A map without `[slip]`.
    None,
    /// By the settings' values ([`SLIP_COLUMNS`]).
    Values,
    /// By their numbers only (a CSV with a `slip` column).
    Numbers,
}

impl SlipNames {
    /// How a map whose columns `has` names its settings.
    fn of(has: impl Fn(&str) -> bool) -> Self {
        if SLIP_COLUMNS.iter().all(|c| has(c)) {
            SlipNames::Values
        } else if has("slip") {
            SlipNames::Numbers
        } else {
            SlipNames::None
        }
    }

    fn describe(self) -> &'static str {
        match self {
            SlipNames::None => "has no slip settings (a sweep without [slip])",
            SlipNames::Values => "names its slip settings by their values",
            SlipNames::Numbers => "names its slip settings by number only (a `slip` column)",
        }
    }
}

/// A map's points and the labels asked for.
struct Labels {
    slip: SlipNames,
    points: BTreeMap<PointKey, Vec<String>>,
}

/// Compares the map `new` with the stored map `golden` on `columns` (each
/// one of [`LABEL_COLUMNS`]; repeats count once). Either may be a
/// `map.parquet` or a CSV (by its `.csv` extension) with a header naming
/// `mass_ratio`, `length_ratio`, the columns compared and, for a sweep with
/// `[slip]`, the [`SLIP_COLUMNS`] (or a `slip` number, matched only with
/// numbers); numbers as Rust or Python print them, which read back as the
/// same doubles. A map of a sweep with `[slip]` and one without are not
/// compared.
pub fn compare_maps(
    new: &Path,
    golden: &Path,
    columns: &[String],
) -> Result<Comparison, SweepError> {
    let mut wanted: Vec<String> = Vec::new();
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
        if !wanted.contains(c) {
            wanted.push(c.clone());
        }
    }
    if wanted.is_empty() {
        return Err(bad(new, "no column to compare: give at least one".into()));
    }
    let (a, b) = (read_labels(new, &wanted)?, read_labels(golden, &wanted)?);
    if a.slip != b.slip {
        return Err(bad(
            new,
            format!(
                "cannot be matched with {}: it {}, the other {}",
                golden.display(),
                a.slip.describe(),
                b.slip.describe()
            ),
        ));
    }
    let mut out = Comparison {
        columns: wanted.clone(),
        common: 0,
        only_new: Vec::new(),
        only_golden: b
            .points
            .keys()
            .filter(|k| !a.points.contains_key(*k))
            .cloned()
            .collect(),
        differences: Vec::new(),
    };
    for (key, labels) in &a.points {
        let Some(stored) = b.points.get(key) else {
            out.only_new.push(key.clone());
            continue;
        };
        out.common += 1;
        for ((column, new), golden) in wanted.iter().zip(labels).zip(stored) {
            if new != golden {
                out.differences.push(Difference {
                    point: key.clone(),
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

/// A slip setting's name from its values (`None`: a null or empty field).
fn slip_name(model: &str, surface: &str, numbers: &[(&str, Option<f64>)]) -> String {
    let mut name = model.to_string();
    if !surface.is_empty() {
        name += &format!(" surface={surface}");
    }
    for (k, v) in numbers {
        if let Some(v) = v {
            name += &format!(" {k}={v:?}");
        }
    }
    name
}

fn read_labels(path: &Path, columns: &[String]) -> Result<Labels, SweepError> {
    let (slip, keys, labels) = if is_csv(path) {
        read_csv(path, columns)?
    } else {
        read_parquet(path, columns)?
    };
    if keys.is_empty() {
        return Err(bad(path, "holds no grid points: is it a map?".into()));
    }
    let mut points = BTreeMap::new();
    for (i, key) in keys.into_iter().enumerate() {
        let row = labels.iter().map(|c| c[i].clone()).collect();
        match points.entry(key) {
            std::collections::btree_map::Entry::Vacant(v) => {
                v.insert(row);
            }
            std::collections::btree_map::Entry::Occupied(o) => {
                return Err(bad(
                    path,
                    format!(
                        "the point {} is there twice: is it a map (one row per grid point)?",
                        o.key()
                    ),
                ));
            }
        }
    }
    Ok(Labels { slip, points })
}

type Read = (SlipNames, Vec<PointKey>, Vec<Vec<String>>);

fn read_parquet(path: &Path, columns: &[String]) -> Result<Read, SweepError> {
    // What cannot be read as a table is no map: refused as input, with the
    // likely reason.
    let unreadable = |e: landshark_store::StoreError| {
        // The store's message starts with the path, which `bad` gives.
        let e = e.to_string();
        let prefix = format!("{}: ", path.display());
        let e = e.strip_prefix(&prefix).unwrap_or(&e);
        bad(
            path,
            format!(
                "cannot be read as a map: {e}; give a map.parquet as landshark wrote it (a map \
                 rewritten by pandas or polars may use types or a compression landshark does \
                 not read: keep a byte copy or a CSV export instead), or a CSV with the .csv \
                 extension"
            ),
        )
    };
    let names = column_names(path).map_err(unreadable)?;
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
    let slip = SlipNames::of(has);
    let mut fields = vec![
        Field::new("mass_ratio", ColumnKind::OptF64),
        Field::new("length_ratio", ColumnKind::OptF64),
    ];
    if slip == SlipNames::Values {
        for c in SLIP_COLUMNS {
            let kind = if matches!(c, "slip_model" | "surface") {
                ColumnKind::Str
            } else {
                ColumnKind::OptF64
            };
            fields.push(Field::new(c, kind));
        }
    } else if slip == SlipNames::Numbers {
        fields.push(Field::new("slip", ColumnKind::I64));
    }
    fields.extend(
        LABEL_COLUMNS
            .into_iter()
            .filter(|l| columns.iter().any(|c| c == l))
            .map(|l| Field::new(l, ColumnKind::Str)),
    );
    let t = read_table(path, &fields).map_err(unreadable)?;
    let opt = |name: &str| match t.column(name) {
        Some(Values::OptF64(v)) => Ok(v),
        _ => Err(bad(path, format!("column `{name}` must be float64"))),
    };
    let text = |name: &str| match t.column(name) {
        Some(Values::Str(v)) => Ok(v),
        _ => Err(bad(path, format!("column `{name}` must hold text"))),
    };
    let ratio = |name: &str, i: usize, v: Option<f64>| {
        v.filter(|x| x.is_finite() && *x > 0.0).ok_or_else(|| {
            bad(
                path,
                format!("row {i}: `{name}` is null or not a ratio > 0"),
            )
        })
    };
    let (m, l) = (opt("mass_ratio")?, opt("length_ratio")?);
    // The slip columns, looked up once for all rows.
    let numbers_of: Vec<(&str, &Vec<Option<f64>>)> = match slip {
        SlipNames::Values => SLIP_COLUMNS[2..]
            .iter()
            .map(|&c| opt(c).map(|v| (c, v)))
            .collect::<Result<_, _>>()?,
        _ => Vec::new(),
    };
    let (models, surfaces) = match slip {
        SlipNames::Values => (text("slip_model")?, text("surface")?),
        _ => (&Vec::new(), &Vec::new()),
    };
    let settings = match (slip, t.column("slip")) {
        (SlipNames::Numbers, Some(Values::I64(s))) => Some(s),
        (SlipNames::Numbers, _) => {
            return Err(bad(path, "column `slip` must be int64".into()));
        }
        _ => None,
    };
    let mut keys = Vec::with_capacity(m.len());
    for i in 0..m.len() {
        let name = match slip {
            SlipNames::None => String::new(),
            SlipNames::Numbers => format!("setting {}", settings.map_or(0, |s| s[i])),
            SlipNames::Values => {
                let numbers: Vec<(&str, Option<f64>)> =
                    numbers_of.iter().map(|&(c, v)| (c, v[i])).collect();
                slip_name(&models[i], &surfaces[i], &numbers)
            }
        };
        keys.push(PointKey::new(
            ratio("mass_ratio", i, m[i])?,
            ratio("length_ratio", i, l[i])?,
            name,
        ));
    }
    let labels: Vec<Vec<String>> = columns
        .iter()
        .map(|c| text(c).cloned())
        .collect::<Result<_, _>>()?;
    // A map's labels are never empty; a null one reads as empty text.
    for (c, values) in columns.iter().zip(&labels) {
        if let Some(i) = values.iter().position(String::is_empty) {
            return Err(bad(path, format!("row {i}: `{c}` is null or empty")));
        }
    }
    Ok((slip, keys, labels))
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
    let bytes = std::fs::read(path).map_err(|e| SweepError::io(path, e))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| bad(path, "is not UTF-8 text: is it a map CSV?".into()))?;
    // A spreadsheet's export may start with a byte-order mark and quote
    // its fields; neither is part of a value.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    // A whole field in quotes, or none: anything else (an unmatched or an
    // inner quote) is not a map's value, and is refused by its line.
    let fields = |line: &str, line_no: usize| -> Result<Vec<String>, SweepError> {
        line.split(',')
            .map(|f| {
                let f = f.trim();
                let inner = match f.strip_prefix('"') {
                    Some(q) => q.strip_suffix('"'),
                    None => Some(f),
                };
                inner
                    .filter(|v| !v.contains('"'))
                    .map(str::to_string)
                    .ok_or_else(|| {
                        bad(
                            path,
                            format!(
                                "line {line_no}: the field {f} has an unmatched or inner quote; \
                                 a map CSV's fields are plain or quoted whole"
                            ),
                        )
                    })
            })
            .collect()
    };
    if text.trim().is_empty() {
        return Err(bad(
            path,
            "is empty: a map CSV starts with a header line".into(),
        ));
    }
    let mut lines = text.lines();
    let header: Vec<String> = fields(lines.next().unwrap_or_default(), 1)?;
    let find = |c: &str| header.iter().position(|h| h == c);
    let at = |c: &str| {
        find(c).ok_or_else(|| {
            bad(
                path,
                format!(
                    "no column `{c}` in its header ({}); a stored map's CSV names mass_ratio, length_ratio, the columns compared and, with slip, {}",
                    header.join(","),
                    SLIP_COLUMNS.join(", ")
                ),
            )
        })
    };
    let (im, il) = (at("mass_ratio")?, at("length_ratio")?);
    let slip = SlipNames::of(|c| find(c).is_some());
    let slip_at: Vec<usize> = match slip {
        SlipNames::Values => SLIP_COLUMNS
            .iter()
            .map(|c| at(c))
            .collect::<Result<_, _>>()?,
        SlipNames::Numbers => vec![at("slip")?],
        SlipNames::None => Vec::new(),
    };
    let ic = columns
        .iter()
        .map(|c| at(c))
        .collect::<Result<Vec<_>, _>>()?;
    let mut keys = Vec::new();
    let mut labels = vec![Vec::new(); columns.len()];
    for (n, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let line_no = n + 2;
        let f: Vec<String> = fields(line, line_no)?;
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
        let number = |i: usize| -> Result<Option<f64>, SweepError> {
            let v = get(i)?;
            if v.is_empty() {
                return Ok(None);
            }
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .map(Some)
                .ok_or_else(|| bad(path, format!("line {line_no}: `{v}` is not a number")))
        };
        let ratio = |i: usize| {
            number(i)?.filter(|x| *x > 0.0).ok_or_else(|| {
                bad(
                    path,
                    format!(
                        "line {line_no}: `{}` is not a ratio > 0",
                        f.get(i).map_or("", String::as_str)
                    ),
                )
            })
        };
        let name = match slip {
            SlipNames::None => String::new(),
            SlipNames::Numbers => {
                let v = get(slip_at[0])?;
                let k = v.parse::<i64>().map_err(|_| {
                    bad(
                        path,
                        format!("line {line_no}: slip `{v}` is not a setting number"),
                    )
                })?;
                format!("setting {k}")
            }
            SlipNames::Values => {
                let numbers = SLIP_COLUMNS[2..]
                    .iter()
                    .zip(&slip_at[2..])
                    .map(|(&c, &i)| number(i).map(|v| (c, v)))
                    .collect::<Result<Vec<_>, _>>()?;
                slip_name(get(slip_at[0])?, get(slip_at[1])?, &numbers)
            }
        };
        keys.push(PointKey::new(ratio(im)?, ratio(il)?, name));
        for (out, &i) in labels.iter_mut().zip(&ic) {
            out.push(get(i)?.to_string());
        }
    }
    Ok((slip, keys, labels))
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
        // An unmatched or inner quote is refused by its line, not read as
        // a label that then differs.
        for bad in ["\"increasing", "incr\"easing", "\"inc\"reasing\""] {
            let broken = csv(
                d.path(),
                "b.csv",
                &format!("mass_ratio,length_ratio,region_empirical\n0.1,0.2,{bad}\n"),
            );
            let e = compare_maps(&broken, &golden, &cols)
                .unwrap_err()
                .to_string();
            assert!(e.contains("line 2") && e.contains("quote"), "{e}");
        }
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
                "line 2: `x` is not a number",
            ),
            (
                "mass_ratio,length_ratio,region_empirical\n1,-2,neutral\n",
                "line 2: `-2` is not a ratio > 0",
            ),
            (
                "mass_ratio,length_ratio,region_empirical\n",
                "holds no grid points",
            ),
            ("", "is empty"),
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

    /// Slip settings are matched by their values, not by their numbers:
    /// the same sweep with its surfaces in another order agrees; a slip map
    /// and an ideal one are not compared.
    #[test]
    fn slip_settings_match_by_their_values() {
        let d = tempfile::tempdir().unwrap();
        let cols = vec!["region_empirical".to_string()];
        let head = "mass_ratio,length_ratio,slip,slip_model,surface,a1,a2,B,C,D,E,g,v_eps,region_empirical\n";
        let ice = "pacejka,ice,,,4.0,2.0,0.1,1.0,9.81,0.001";
        let dry = "pacejka,dry,,,10.0,1.9,1.0,0.97,9.81,0.001";
        let a = csv(
            d.path(),
            "a.csv",
            &format!("{head}2,0.5,0,{ice},decreasing\n2,0.5,1,{dry},increasing\n"),
        );
        let b = csv(
            d.path(),
            "b.csv",
            &format!("{head}2,0.5,0,{dry},increasing\n2,0.5,1,{ice},decreasing\n"),
        );
        let c = compare_maps(&a, &b, &cols).unwrap();
        assert!(c.same() && c.common == 2, "{c:?}");
        let ideal = csv(
            d.path(),
            "i.csv",
            "mass_ratio,length_ratio,region_empirical\n2,0.5,decreasing\n",
        );
        let e = compare_maps(&a, &ideal, &cols).unwrap_err().to_string();
        assert!(e.contains("names its slip settings by their values"), "{e}");
        assert!(e.contains("has no slip settings"), "{e}");
    }
}
