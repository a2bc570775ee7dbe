//! The `[slip]` table of a sweep spec: the keys of the simulate spec's
//! `[slip]` (see [`crate::slip`]), where every numeric key may also be an
//! axis and `surface` a list.
//!
//! ```toml
//! [slip]
//! model = "linear"
//! a = { logspace = [1e-4, 1e-1, 7] }   # or a number, { linspace = ... }, { values = [...] }
//! ```
//! ```toml
//! [slip]
//! model = "pacejka"
//! surface = ["ice", "snow", "dry"]     # or one name
//! ```
//!
//! The slip settings are the cartesian product of the keys' values, in the
//! fixed key order [`KEYS`] (first key outermost); each is validated as the
//! simulate spec's `[slip]` would be. `model = "none"` with no other key is
//! the ideal sweep, the same spec as no `[slip]` at all.

use landshark_dynamics::{Num, SlipLaw, Surface};

use super::{invalid, parse_axis, Domain, RawAxis};
use crate::slip::SlipSpec;
use crate::SpecError;

/// The keys of `[slip]` besides `model`, in the order of the product.
pub const KEYS: [&str; 10] = ["a", "a1", "a2", "surface", "B", "C", "D", "E", "g", "v_eps"];

/// Most slip settings per sweep: each multiplies the cells of every grid
/// point, and slip cells cost milliseconds each.
pub const MAX_SLIP_SETTINGS: usize = 10_000;

/// One slip setting of a sweep: a law and where it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipSetting {
    /// Its number, from 0, in the order of the product.
    pub index: usize,
    /// The law.
    pub law: SlipLaw,
    /// The surface preset that gave the Pacejka coefficients, if one did.
    pub surface: Option<Surface>,
}

/// The validated `[slip]` table of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSlip {
    /// The canonical table (what is hashed).
    pub(super) table: toml::Table,
    /// Every setting, in the order of the product.
    pub settings: Vec<SlipSetting>,
}

/// One key's values.
#[derive(Debug, Clone, PartialEq)]
enum Values {
    Numbers(Vec<f64>),
    Names(Vec<String>),
}

impl Values {
    fn len(&self) -> usize {
        match self {
            Values::Numbers(v) => v.len(),
            Values::Names(v) => v.len(),
        }
    }
}

fn field(key: &str) -> String {
    format!("[slip] {key}")
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// A numeric key: a number or an axis; returns the values and their
/// canonical form.
fn numbers(key: &str, v: &toml::Value) -> Result<(Vec<f64>, toml::Value), SpecError> {
    let f = field(key);
    let values = if let Some(x) = number(v) {
        vec![x]
    } else if let toml::Value::Table(t) = v {
        let raw: RawAxis = toml::Value::Table(t.clone()).try_into().map_err(|e| {
            invalid(
                &f,
                format!(
                    "{}; give a number or an axis {{ logspace = [lo, hi, n] }}, {{ linspace = [lo, hi, n] }} or {{ values = [...] }}",
                    e.to_string().trim()
                ),
            )
        })?;
        let axis = parse_axis(&f, &raw, Domain::Number)?;
        let canonical = toml::Value::try_from(axis.to_raw())
            .map_err(|e| invalid(&f, format!("cannot be written back: {e}")))?;
        return Ok((check_numbers(key, axis.values())?, canonical));
    } else {
        return Err(invalid(
            &f,
            format!(
                "is {}; give a number or an axis {{ logspace = [lo, hi, n] }}, {{ linspace = [lo, hi, n] }} or {{ values = [...] }}",
                a_kind(v)
            ),
        ));
    };
    let canonical = toml::Value::Float(values[0]);
    Ok((check_numbers(key, values)?, canonical))
}

/// Every slip parameter is a finite number > 0, except the curvature
/// factor `E`, which only needs to be finite.
fn check_numbers(key: &str, values: Vec<f64>) -> Result<Vec<f64>, SpecError> {
    let any_sign = key == "E";
    if let Some(x) = values
        .iter()
        .find(|x| !x.is_finite() || (!any_sign && **x <= 0.0))
    {
        let what = match key {
            "a" | "a1" | "a2" => "the skid compliance (rad/N) must be a finite number > 0; the ideal constraints are `model = \"none\"`",
            "v_eps" => "the regularisation speed (m/s) must be a finite number > 0",
            "g" => "the gravitational acceleration (m/s^2) must be a finite number > 0, e.g. 9.81",
            "E" => "must be a finite number",
            _ => "must be a finite number > 0; or give a surface preset (dry, wet, snow, ice)",
        };
        return Err(invalid(&field(key), format!("{}: {what}", Num(*x))));
    }
    Ok(values)
}

/// `surface`: one name or a list of distinct names.
fn names(v: &toml::Value) -> Result<(Vec<String>, toml::Value), SpecError> {
    let f = field("surface");
    let list: Vec<String> = match v {
        toml::Value::String(s) => vec![s.clone()],
        toml::Value::Array(a) => a
            .iter()
            .map(|x| match x {
                toml::Value::String(s) => Ok(s.clone()),
                other => Err(invalid(
                    &f,
                    format!(
                        "lists a {}; list surface names: \"dry\", \"wet\", \"snow\", \"ice\"",
                        other.type_str()
                    ),
                )),
            })
            .collect::<Result<_, _>>()?,
        other => {
            return Err(invalid(
                &f,
                format!(
                    "is {}; give a surface name or a list of them (\"dry\", \"wet\", \"snow\", \"ice\")",
                    a_kind(other)
                ),
            ))
        }
    };
    if list.is_empty() {
        return Err(invalid(&f, "the list is empty; give at least one surface"));
    }
    for (i, s) in list.iter().enumerate() {
        s.parse::<Surface>().map_err(|m| invalid(&f, m))?;
        if list[..i].contains(s) {
            return Err(invalid(
                &f,
                format!("\"{s}\" is listed twice; list each surface once"),
            ));
        }
    }
    let canonical = match v {
        toml::Value::String(_) => v.clone(),
        _ => toml::Value::Array(list.iter().cloned().map(toml::Value::String).collect()),
    };
    Ok((list, canonical))
}

/// Parses the `[slip]` table of a sweep spec; `Ok(None)` for the ideal
/// constraints (`model = "none"`). `reduced` says whether the spec's
/// model is the reduced one, which has no slip counterpart.
pub(super) fn parse(table: &toml::Table, reduced: bool) -> Result<Option<SweepSlip>, SpecError> {
    if let Some(k) = table
        .keys()
        .find(|k| k.as_str() != "model" && !KEYS.contains(&k.as_str()))
    {
        return Err(invalid(
            &field(k),
            format!(
                "unknown key `{k}`; [slip] takes model and {}",
                KEYS.join(", ")
            ),
        ));
    }
    let model = match table.get("model") {
        Some(toml::Value::String(m)) => m.clone(),
        Some(toml::Value::Array(_)) => return Err(invalid(
            "[slip] model",
            "cannot be an axis: run one sweep per slip model (\"none\", \"linear\", \"linear-directional\" or \"pacejka\")",
        )),
        Some(other) => {
            return Err(invalid(
                "[slip] model",
                format!(
                    "is {}; give \"none\", \"linear\" or \"pacejka\"",
                    a_kind(other)
                ),
            ))
        }
        None => {
            return Err(invalid(
                "[slip] model",
                "missing: give \"none\" (ideal constraints), \"linear\" or \"pacejka\"",
            ))
        }
    };
    let mut canonical = toml::Table::new();
    canonical.insert("model".into(), toml::Value::String(model.clone()));
    let mut keys: Vec<(&'static str, Values)> = Vec::new();
    for key in KEYS {
        let Some(v) = table.get(key) else { continue };
        let (values, c) = if key == "surface" {
            let (n, c) = names(v)?;
            (Values::Names(n), c)
        } else {
            let (n, c) = numbers(key, v)?;
            (Values::Numbers(n), c)
        };
        canonical.insert(key.into(), c);
        keys.push((key, values));
    }
    let count = keys
        .iter()
        .fold(1usize, |n, (_, v)| n.saturating_mul(v.len()));
    if count > MAX_SLIP_SETTINGS {
        return Err(invalid(
            "[slip]",
            format!(
                "{count} slip settings (the product of the axes' lengths), more than the limit of {MAX_SLIP_SETTINGS}; use shorter axes"
            ),
        ));
    }
    let mut settings = Vec::with_capacity(count);
    for index in 0..count {
        let (spec, surface) = setting(&model, &keys, index);
        let law = spec.to_law()?;
        if law.is_some() && reduced {
            return Err(invalid(
                "[slip] model",
                "there is no reduced model under slip (the reduction needs the ideal constraints); set model = \"full\" or remove [slip]",
            ));
        }
        match law {
            Some(law) => settings.push(SlipSetting {
                index,
                law,
                surface,
            }),
            // `model = "none"`: to_law refused any other key.
            None => return Ok(None),
        }
    }
    Ok(Some(SweepSlip {
        table: canonical,
        settings,
    }))
}

/// The scalar `[slip]` of setting `index` (last key innermost) and its
/// surface preset.
fn setting(
    model: &str,
    keys: &[(&'static str, Values)],
    index: usize,
) -> (SlipSpec, Option<Surface>) {
    let mut spec = SlipSpec {
        model: model.to_string(),
        a: None,
        a1: None,
        a2: None,
        surface: None,
        b: None,
        c: None,
        d: None,
        e: None,
        g: None,
        v_eps: None,
    };
    let mut rest = index;
    for (key, values) in keys.iter().rev() {
        let i = rest % values.len();
        rest /= values.len();
        match values {
            Values::Names(n) => spec.surface = Some(n[i].clone()),
            Values::Numbers(x) => {
                let slot = match *key {
                    "a" => &mut spec.a,
                    "a1" => &mut spec.a1,
                    "a2" => &mut spec.a2,
                    "B" => &mut spec.b,
                    "C" => &mut spec.c,
                    "D" => &mut spec.d,
                    "E" => &mut spec.e,
                    "g" => &mut spec.g,
                    _ => &mut spec.v_eps,
                };
                *slot = Some(x[i]);
            }
        }
    }
    let surface = spec.surface.as_deref().and_then(|s| s.parse().ok());
    (spec, surface)
}

impl SweepSlip {
    /// The canonical `[slip]` table.
    pub fn table(&self) -> &toml::Table {
        &self.table
    }
}

/// A TOML value's kind with its article, for messages: "an array", "a string".
fn a_kind(v: &toml::Value) -> String {
    let kind = v.type_str();
    let article = if kind.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    };
    format!("{article} {kind}")
}
