//! Robot parameters: the masses, half-lengths and inertias of the two links.
//!
//! The paper's Lagrangian (eq. 8) uses `J_i = M_i L_i^2`; that is the default
//! here. Other inertias are accepted, and every formula in this crate that
//! depends on them is derived for general `J_i` (see `docs/derivation.md`).

use crate::error::ParamError;

/// Physical parameters of a Land-shark.
///
/// `l1` and `l2` are *half* the link lengths, as in the paper: the distance
/// from each link's centre of mass (where its wheel pair sits) to the joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robot {
    /// Mass of link 1 (kg).
    pub m1: f64,
    /// Mass of link 2 (kg).
    pub m2: f64,
    /// Half-length of link 1 (m).
    pub l1: f64,
    /// Half-length of link 2 (m).
    pub l2: f64,
    /// Moment of inertia of link 1 about its centre of mass (kg m^2).
    pub j1: f64,
    /// Moment of inertia of link 2 about its centre of mass (kg m^2).
    pub j2: f64,
}

/// Optional overrides used by [`Robot::from_ratios`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RatioOptions {
    /// Mass of link 1; 1 kg when `None`.
    pub m1: Option<f64>,
    /// Half-length of link 1; 1 m when `None`.
    pub l1: Option<f64>,
    /// Inertia of link 1; `m1 l1^2` when `None`.
    pub j1: Option<f64>,
    /// Inertia of link 2; `m2 l2^2` when `None`.
    pub j2: Option<f64>,
}

/// Every mass (kg), length (m), the ratios M2/M1 and L2/L1, and each
/// inertia against the paper's `M_i L_i^2`, lie in
/// `[1 / SCALE_LIMIT, SCALE_LIMIT]`: a sweep's grid is bounded the same way.
pub const SCALE_LIMIT: f64 = 1e6;

impl Robot {
    /// Builds a robot from absolute values, with the paper's inertias
    /// `J_i = M_i L_i^2` unless given.
    pub fn new(
        m1: f64,
        m2: f64,
        l1: f64,
        l2: f64,
        j1: Option<f64>,
        j2: Option<f64>,
    ) -> Result<Self, ParamError> {
        check_positive("m1", m1)?;
        check_positive("m2", m2)?;
        check_positive("l1", l1)?;
        check_positive("l2", l2)?;
        let j1 = j1.unwrap_or(m1 * l1 * l1);
        let j2 = j2.unwrap_or(m2 * l2 * l2);
        check_positive("j1", j1)?;
        check_positive("j2", j2)?;
        // The motion does not depend on the units, so every size can be
        // brought near 1; the ratios are the robot's shape.
        let units = "choose units that bring it near 1: the motion does not depend on them";
        let shape = "the links' proportions";
        // The shape first: a ratio given as such is named as such.
        for (field, value, what, fix) in [
            (
                "M2/M1",
                m2 / m1,
                shape,
                "the model loses the lighter link's digits",
            ),
            (
                "L2/L1",
                l2 / l1,
                shape,
                "the model loses the shorter link's digits",
            ),
            ("m1", m1, "kg", units),
            ("m2", m2, "kg", units),
            ("l1", l1, "m", units),
            ("l2", l2, "m", units),
            (
                "j1 / (m1 l1^2)",
                j1 / (m1 * l1 * l1),
                "link 1's inertia against the paper's M1 L1^2",
                "leave j1 out for the paper's inertia",
            ),
            (
                "j2 / (m2 l2^2)",
                j2 / (m2 * l2 * l2),
                "link 2's inertia against the paper's M2 L2^2",
                "leave j2 out for the paper's inertia",
            ),
        ] {
            if !(1.0 / SCALE_LIMIT..=SCALE_LIMIT).contains(&value) {
                return Err(ParamError::OutOfScale {
                    field,
                    value,
                    what,
                    fix,
                });
            }
        }
        Ok(Self {
            m1,
            m2,
            l1,
            l2,
            j1,
            j2,
        })
    }

    /// Builds a robot from `mass_ratio = M2/M1` and `length_ratio = L2/L1`,
    /// with `M1 = L1 = 1` unless overridden.
    pub fn from_ratios(
        mass_ratio: f64,
        length_ratio: f64,
        opts: RatioOptions,
    ) -> Result<Self, ParamError> {
        check_positive("mass_ratio", mass_ratio)?;
        check_positive("length_ratio", length_ratio)?;
        let m1 = opts.m1.unwrap_or(1.0);
        let l1 = opts.l1.unwrap_or(1.0);
        check_positive("m1", m1)?;
        check_positive("l1", l1)?;
        Self::new(m1, mass_ratio * m1, l1, length_ratio * l1, opts.j1, opts.j2)
    }

    /// The paper's robot with `J_i = M_i L_i^2` and unit link 1.
    pub fn paper(mass_ratio: f64, length_ratio: f64) -> Result<Self, ParamError> {
        Self::from_ratios(mass_ratio, length_ratio, RatioOptions::default())
    }

    /// `M2 / M1`.
    pub fn mass_ratio(&self) -> f64 {
        self.m2 / self.m1
    }

    /// `L2 / L1`.
    pub fn length_ratio(&self) -> f64 {
        self.l2 / self.l1
    }

    /// Total mass `m0 = M1 + M2`.
    pub fn total_mass(&self) -> f64 {
        self.m1 + self.m2
    }

    /// Two-body reduced mass `M1 M2 / (M1 + M2)`.
    pub fn reduced_mass(&self) -> f64 {
        self.m1 * self.m2 / self.total_mass()
    }

    /// `M1 / (M1 + M2)`: how far link 2's centre lies from the centre of mass,
    /// as a fraction of the distance between the two wheel pairs.
    pub fn mu1(&self) -> f64 {
        self.m1 / self.total_mass()
    }

    /// `M2 / (M1 + M2)`.
    pub fn mu2(&self) -> f64 {
        self.m2 / self.total_mass()
    }

    /// True when the inertias are the paper's `J_i = M_i L_i^2` (to rounding),
    /// the case in which eq. 24 and the lemmas of section 3 hold as printed.
    pub fn has_paper_inertia(&self) -> bool {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
        close(self.j1, self.m1 * self.l1 * self.l1) && close(self.j2, self.m2 * self.l2 * self.l2)
    }

    /// The same robot with every mass and inertia multiplied by `k`.
    pub fn scale_masses(&self, k: f64) -> Self {
        Self {
            m1: self.m1 * k,
            m2: self.m2 * k,
            j1: self.j1 * k,
            j2: self.j2 * k,
            ..*self
        }
    }

    /// The same robot with every length multiplied by `k` (inertias by `k^2`).
    pub fn scale_lengths(&self, k: f64) -> Self {
        Self {
            l1: self.l1 * k,
            l2: self.l2 * k,
            j1: self.j1 * k * k,
            j2: self.j2 * k * k,
            ..*self
        }
    }
}

fn check_positive(field: &'static str, value: f64) -> Result<(), ParamError> {
    if !value.is_finite() {
        return Err(ParamError::NotFinite { field, value });
    }
    if value <= 0.0 {
        return Err(ParamError::NotPositive { field, value });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_shapes_beyond_a_millionfold_are_refused_by_name() {
        // The sweep's grid corners are robots.
        assert!(Robot::paper(SCALE_LIMIT, 1.0 / SCALE_LIMIT).is_ok());
        let field = |r: Result<Robot, ParamError>| match r.unwrap_err() {
            ParamError::OutOfScale { field, .. } => field,
            other => panic!("{other}"),
        };
        assert_eq!(field(Robot::paper(1e300, 1.0)), "M2/M1");
        assert_eq!(field(Robot::paper(1.0, 1e-7)), "L2/L1");
        assert_eq!(
            field(Robot::new(1e-200, 2e-200, 1.0, 1.0, None, None)),
            "m1"
        );
        assert_eq!(field(Robot::new(1.0, 1.0, 1e7, 1e7, None, None)), "l1");
        assert_eq!(
            field(Robot::new(1.0, 2.1, 1.0, 0.5, None, Some(1e30))),
            "j2 / (m2 l2^2)"
        );
        let e = Robot::paper(1e300, 1.0).unwrap_err().to_string();
        assert!(e.contains("1e300") && e.contains("[1e-6, 1e6]"), "{e}");
    }

    #[test]
    fn ratios_build_unit_link_one() {
        let r = Robot::paper(2.1, 0.5).unwrap();
        assert_eq!((r.m1, r.l1), (1.0, 1.0));
        assert!((r.m2 - 2.1).abs() < 1e-15 && (r.l2 - 0.5).abs() < 1e-15);
        assert!((r.j2 - 2.1 * 0.25).abs() < 1e-15);
        assert!(r.has_paper_inertia());
    }

    #[test]
    fn validation_names_the_field() {
        let e = Robot::new(1.0, -2.0, 1.0, 1.0, None, None).unwrap_err();
        assert!(e.to_string().contains("m2"), "{e}");
        let e = Robot::new(1.0, 1.0, f64::NAN, 1.0, None, None).unwrap_err();
        assert!(e.to_string().contains("l1"), "{e}");
        let e = Robot::new(1.0, 1.0, 1.0, 1.0, Some(0.0), None).unwrap_err();
        assert!(e.to_string().contains("j1"), "{e}");
        let e = Robot::paper(f64::INFINITY, 1.0).unwrap_err();
        assert!(e.to_string().contains("mass_ratio"), "{e}");
    }

    #[test]
    fn scaling_keeps_ratios() {
        let r = Robot::paper(0.48, 2.0).unwrap();
        let s = r.scale_masses(3.0).scale_lengths(0.5);
        assert!((s.mass_ratio() - r.mass_ratio()).abs() < 1e-15);
        assert!((s.length_ratio() - r.length_ratio()).abs() < 1e-15);
        assert!(s.has_paper_inertia());
    }
}
