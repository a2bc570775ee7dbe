//! The `[slip]` table: which wheel-skid law replaces the ideal constraints.
//!
//! ```toml
//! [slip]
//! model = "linear"      # "none" | "linear" | "linear-directional" | "pacejka"
//! a = 0.05              # rad/N, both wheel pairs; or a1 = ..., a2 = ...
//! v_eps = 1e-4          # m/s, optional: regularisation at zero wheel speed
//!                       # (default 1e-4; 1e-6 for linear-directional)
//! ```
//! ```toml
//! [slip]
//! model = "pacejka"
//! surface = "ice"       # "dry" | "wet" | "snow" | "ice"; or B, C, D (and E, default 1)
//! g = 9.81              # m/s^2, optional: normal load N_i = M_i g
//! v_eps = 1e-3          # m/s, optional: regularises the slip angle at zero rolling speed
//! ```

use serde::Deserialize;

use landshark_dynamics::slip::{
    DEFAULT_G, DEFAULT_V_EPS_LINEAR, DEFAULT_V_EPS_LINEAR_DIRECTIONAL, DEFAULT_V_EPS_PACEJKA,
};
use landshark_dynamics::{MagicFormula, SlipLaw, Surface};

use crate::SpecError;

/// The `[slip]` table as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlipSpec {
    /// `"none"`, `"linear"`, `"linear-directional"` or `"pacejka"`.
    pub model: String,
    /// Skid compliance of both wheel pairs (rad/N, linear).
    pub a: Option<f64>,
    /// Skid compliance of wheel pair 1 (rad/N, linear).
    pub a1: Option<f64>,
    /// Skid compliance of wheel pair 2 (rad/N, linear).
    pub a2: Option<f64>,
    /// Surface preset (pacejka).
    pub surface: Option<String>,
    /// Magic-Formula stiffness factor (pacejka).
    #[serde(rename = "B")]
    pub b: Option<f64>,
    /// Magic-Formula shape factor (pacejka).
    #[serde(rename = "C")]
    pub c: Option<f64>,
    /// Magic-Formula peak factor (pacejka).
    #[serde(rename = "D")]
    pub d: Option<f64>,
    /// Magic-Formula curvature factor (pacejka, default 1).
    #[serde(rename = "E")]
    pub e: Option<f64>,
    /// Gravitational acceleration for the normal loads (m/s^2, pacejka).
    pub g: Option<f64>,
    /// Regularisation speed (m/s).
    pub v_eps: Option<f64>,
}

fn field(key: &str) -> String {
    format!("[slip] {key}")
}

impl SlipSpec {
    /// The keys given, by name.
    fn given(&self) -> Vec<&'static str> {
        let opt = |k: &'static str, set: bool| set.then_some(k);
        [
            opt("a", self.a.is_some()),
            opt("a1", self.a1.is_some()),
            opt("a2", self.a2.is_some()),
            opt("surface", self.surface.is_some()),
            opt("B", self.b.is_some()),
            opt("C", self.c.is_some()),
            opt("D", self.d.is_some()),
            opt("E", self.e.is_some()),
            opt("g", self.g.is_some()),
            opt("v_eps", self.v_eps.is_some()),
        ]
        .into_iter()
        .flatten()
        .collect()
    }

    /// Refuses keys that belong to another model.
    fn only(&self, model: &str, allowed: &[&str]) -> Result<(), SpecError> {
        match self.given().into_iter().find(|k| !allowed.contains(k)) {
            Some(k) => Err(SpecError::invalid(
                field(k),
                format!(
                    "`{k}` does not apply to model = \"{model}\"; remove it (linear and linear-directional take a or a1, a2; \
                     pacejka takes surface or B, C, D, E, and g; both take v_eps)"
                ),
            )),
            None => Ok(()),
        }
    }

    /// The law, or `None` for `model = "none"` (the ideal constraints).
    pub fn to_law(&self) -> Result<Option<SlipLaw>, SpecError> {
        let law = match self.model.as_str() {
            "none" => {
                self.only("none", &[])?;
                return Ok(None);
            }
            name @ ("linear" | "linear-directional") => {
                self.only(name, &["a", "a1", "a2", "v_eps"])?;
                let a = match (self.a, self.a1, self.a2) {
                    (Some(a), None, None) => [a, a],
                    (None, Some(a1), Some(a2)) => [a1, a2],
                    (Some(_), _, _) => {
                        return Err(SpecError::invalid(
                            field("a"),
                            "give either `a` (both wheel pairs) or `a1` and `a2`, not both",
                        ))
                    }
                    (None, None, None) => {
                        return Err(SpecError::invalid(
                            field("a"),
                            "missing: give the skid compliance `a` (rad/N), or `a1` and `a2`",
                        ))
                    }
                    (None, a1, _) => {
                        let missing = if a1.is_none() { "a1" } else { "a2" };
                        return Err(SpecError::invalid(
                            field(missing),
                            "missing: give both `a1` and `a2` (rad/N), or one `a`",
                        ));
                    }
                };
                if name == "linear" {
                    SlipLaw::Linear {
                        a,
                        v_eps: self.v_eps.unwrap_or(DEFAULT_V_EPS_LINEAR),
                    }
                } else {
                    SlipLaw::LinearDirectional {
                        a,
                        v_eps: self.v_eps.unwrap_or(DEFAULT_V_EPS_LINEAR_DIRECTIONAL),
                    }
                }
            }
            "pacejka" => {
                self.only("pacejka", &["surface", "B", "C", "D", "E", "g", "v_eps"])?;
                let explicit = [self.b, self.c, self.d];
                let tyre = match (&self.surface, explicit) {
                    (Some(s), [None, None, None]) if self.e.is_none() => s
                        .parse::<Surface>()
                        .map_err(|m| SpecError::invalid(field("surface"), m))?
                        .coefficients(),
                    (Some(_), _) => {
                        return Err(SpecError::invalid(
                            field("surface"),
                            "give either a `surface` preset or the coefficients B, C, D, E, not both",
                        ))
                    }
                    (None, [Some(b), Some(c), Some(d)]) => MagicFormula {
                        b,
                        c,
                        d,
                        e: self.e.unwrap_or(1.0),
                    },
                    (None, _) => {
                        let missing = ["B", "C", "D"]
                            .into_iter()
                            .zip(explicit)
                            .find(|(_, v)| v.is_none())
                            .map_or("surface", |(k, _)| k);
                        return Err(SpecError::invalid(
                            field(missing),
                            "missing: give `surface` (dry, wet, snow, ice) or all of B, C, D (E defaults to 1)",
                        ));
                    }
                };
                SlipLaw::Pacejka {
                    tyre,
                    g: self.g.unwrap_or(DEFAULT_G),
                    v_eps: self.v_eps.unwrap_or(DEFAULT_V_EPS_PACEJKA),
                }
            }
            other => {
                return Err(SpecError::invalid(
                    field("model"),
                    format!(
                        "unknown slip model \"{other}\"; use \"none\" (ideal constraints), \"linear\" \
                         (the paper's skid angle delta = a lambda), \"linear-directional\" (delta = a \
                         lambda sign(u)) or \"pacejka\" (Magic-Formula tyres)"
                    ),
                ))
            }
        };
        law.validate()
            .map_err(|e| SpecError::invalid(field(e.field), e.to_string()))?;
        Ok(Some(law))
    }
}

/// The `[slip]` table of `law`, every coefficient written out (defaults
/// resolved, each number to the last bit), so that the table read back
/// gives `law` again: the footer of a slip run names what it ran.
pub fn slip_table(law: &SlipLaw) -> String {
    match law {
        SlipLaw::Linear { a, v_eps } | SlipLaw::LinearDirectional { a, v_eps } => format!(
            "[slip]\nmodel = \"{}\"\na1 = {:?}\na2 = {:?}\nv_eps = {v_eps:?}\n",
            law.name(),
            a[0],
            a[1]
        ),
        SlipLaw::Pacejka { tyre, g, v_eps } => format!(
            "[slip]\nmodel = \"pacejka\"\nB = {:?}\nC = {:?}\nD = {:?}\nE = {:?}\ng = {g:?}\nv_eps = {v_eps:?}\n",
            tyre.b, tyre.c, tyre.d, tyre.e
        ),
    }
}

#[cfg(test)]
mod table_tests {
    use super::*;

    #[derive(Deserialize)]
    struct Doc {
        slip: SlipSpec,
    }

    /// The table reads back as the law it was written from, bit for bit.
    #[test]
    fn a_slip_table_reads_back_as_its_law() {
        let tyre = Surface::Snow.coefficients();
        for law in [
            SlipLaw::Linear {
                a: [0.1 / 3.0, 1e-7],
                v_eps: DEFAULT_V_EPS_LINEAR,
            },
            SlipLaw::LinearDirectional {
                a: [0.3, 0.15],
                v_eps: DEFAULT_V_EPS_LINEAR_DIRECTIONAL,
            },
            SlipLaw::Pacejka {
                tyre: MagicFormula { e: 0.97, ..tyre },
                g: DEFAULT_G * 1.1,
                v_eps: std::f64::consts::PI * 1e-4,
            },
        ] {
            let text = slip_table(&law);
            let doc: Doc = crate::from_toml(&text).unwrap();
            assert_eq!(doc.slip.to_law().unwrap(), Some(law), "{text}");
        }
    }
}
