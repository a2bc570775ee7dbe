//! `landshark regions`: the analytic partition at one parameter point.

use landshark_dynamics::{Partition, Region, Robot};

use crate::exit::input;

/// Classify a parameter point by the sign of rho_dot (Lemmas 1-3).
///
/// Prints Lambda = (L1^2 M1 - L2^2 M2) / (L1 L2 (M2 - M1)), the region,
/// the MTI angle phi* (cos 2phi* = Lambda, the |phi| where rho_dot changes
/// sign) and the critical amplitude a*: the amplitude of phi = a sin(wt) at
/// which the net change of rho over one cycle changes sign (independent of
/// w). Regions: increasing (rho_dot > 0 for every gait), decreasing (< 0),
/// gait_dependent_plus (+ near phi = 0, - near |phi| = pi/2),
/// gait_dependent_minus (- then +), neutral (M1 = M2 and L1 = L2).
#[derive(clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// M2 / M1, in [1e-6, 1e6].
    #[arg(long, allow_negative_numbers = true)]
    mass_ratio: f64,
    /// L2 / L1, in [1e-6, 1e6].
    #[arg(long, allow_negative_numbers = true)]
    length_ratio: f64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

fn describe(r: Region) -> &'static str {
    match r {
        Region::Increasing => "rho_dot > 0 for every gait (Lemma 1): the momentum only builds up",
        Region::Decreasing => "rho_dot < 0 for every gait (Lemma 2): the momentum only drains",
        Region::GaitDependentPlus => {
            "rho_dot > 0 near phi = 0, < 0 near |phi| = pi/2 (Lemma 3): small gaits accelerate, gaits violating the MTI decelerate"
        }
        Region::GaitDependentMinus => {
            "rho_dot < 0 near phi = 0, > 0 near |phi| = pi/2 (Lemma 3): small gaits decelerate, large gaits accelerate"
        }
        Region::Neutral => "rho_dot = 0 identically (M1 = M2, L1 = L2)",
    }
}

/// The Lambda and MTI-angle lines, saying once why there is no MTI angle
/// when there is none.
fn lambda_and_mti(p: &Partition) -> Vec<String> {
    let Some(l) = p.lambda() else {
        // M1 = M2: G(phi) = (L2^2 - L1^2) M1 has no phi in it, so its sign
        // (that of L2 - L1) holds for every phi and there is nothing to cross.
        let sign = match p.sign_at(0.0) {
            0 => "rho_dot = 0 for every phi, as L2 = L1",
            1 => "rho_dot > 0 for every phi, as L2 > L1",
            _ => "rho_dot < 0 for every phi, as L2 < L1",
        };
        return vec![format!(
            "Lambda undefined (M1 = M2), so no MTI angle: {sign}"
        )];
    };
    let mti = match p.mti_angle() {
        // At or within rounding of M1 = M2, L1 = L2 there is no sign to keep.
        None if p.region() == Region::Neutral => {
            "MTI angle: none (rho_dot vanishes for every phi, to rounding)".to_string()
        }
        Some(phi) => format!(
            "MTI angle phi* = {phi:.12} rad ({:.4} deg): rho_dot changes sign where cos 2phi crosses Lambda",
            phi.to_degrees()
        ),
        None if l.abs() < 1.0 => format!(
            "MTI angle: none (|Lambda| = {} is 1 to rounding: the point lies on a region boundary, where rho_dot keeps its sign and touches zero only at phi = 0 or |phi| = pi/2)",
            l.abs()
        ),
        None => format!(
            "MTI angle: none (|Lambda| = {:.6} >= 1, so cos 2phi never crosses Lambda and rho_dot keeps its sign)",
            l.abs()
        ),
    };
    vec![format!("Lambda = {l:.12}"), mti]
}

pub fn run(args: Args) -> anyhow::Result<()> {
    for (flag, v) in [
        ("--mass-ratio", args.mass_ratio),
        ("--length-ratio", args.length_ratio),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(input(format!(
                "{flag} {}: give a finite ratio > 0",
                landshark_dynamics::Num(v)
            )));
        }
    }
    let robot =
        Robot::paper(args.mass_ratio, args.length_ratio).map_err(|e| input(e.to_string()))?;
    let p = Partition::new(&robot);
    let region = p.region();
    let lambda = p.lambda();
    let mti = p.mti_angle();
    let a_star = p.critical_amplitude();
    if args.json {
        let v = serde_json::json!({
            "mass_ratio": args.mass_ratio,
            "length_ratio": args.length_ratio,
            "lambda": lambda,
            "region": region.label(),
            "mti_angle": mti,
            "critical_amplitude": a_star,
            "sign_near_zero": p.sign_at(0.0),
            "sign_near_fold": p.sign_at(std::f64::consts::FRAC_PI_2),
        });
        println!("{v}");
        return Ok(());
    }
    println!(
        "M2/M1 = {}, L2/L1 = {}",
        landshark_dynamics::Num(args.mass_ratio),
        landshark_dynamics::Num(args.length_ratio)
    );
    for line in lambda_and_mti(&p) {
        println!("{line}");
    }
    let exact = args.mass_ratio == 1.0 && args.length_ratio == 1.0;
    let why = if region == Region::Neutral && !exact {
        // The partition calls a sign below 1e-13 of its scale zero, so
        // that points on a boundary are classified as on it.
        "rho_dot = 0 to rounding: within 1e-13 of M1 = M2, L1 = L2, where it vanishes identically"
    } else {
        describe(region)
    };
    println!("region: {} ({why})", region.label());
    match a_star {
        Some(a) => println!(
            "critical amplitude a* = {a:.12} rad: phi = a sin(wt) with a < a* {} rho over a cycle, a > a* {} it",
            if p.sign_at(0.0) > 0 { "increases" } else { "decreases" },
            if p.sign_at(0.0) > 0 { "decreases" } else { "increases" }
        ),
        None if region.is_gait_dependent() => println!(
            "critical amplitude: none below pi/2 (the cycle average keeps the small-amplitude sign up to folding)"
        ),
        None => println!("critical amplitude: none (not a gait-dependent region)"),
    }
    Ok(())
}
