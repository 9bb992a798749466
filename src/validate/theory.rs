//! Cutting-force theories the simulated picks are set beside (docs/validation.md): Evans' and
//! Nishimatsu's chisel theories for the 2D section (force per metre of edge, ∝ d) and Evans'
//! point-attack theory with Goktan's modification for the 3D conical pick (∝ d²). Angles in
//! radians, stresses in Pa, depths in m.

use std::f64::consts::PI;

/// The rock's strengths as the theories use them.
#[derive(Clone, Copy, Debug)]
pub struct Rock {
    pub tensile_pa: f64,
    pub compressive_pa: f64,
}

impl Rock {
    /// The calibration targets of the paper's sandstone (section 6).
    pub const PAPER_SANDSTONE: Rock = Rock {
        tensile_pa: 12.3e6,
        compressive_pa: 127.8e6,
    };

    /// Mohr–Coulomb through the uniaxial tensile and compressive states:
    /// sin φ = (σc − σt)/(σc + σt) and cohesion c = √(σc σt)/2.
    pub fn friction_angle(&self) -> f64 {
        let (c, t) = (self.compressive_pa, self.tensile_pa);
        ((c - t) / (c + t)).asin()
    }

    pub fn cohesion_pa(&self) -> f64 {
        0.5 * (self.compressive_pa * self.tensile_pa).sqrt()
    }
}

/// Evans (1962) chisel pick of rake angle `rake`: the chip breaks in tension along a circular
/// arc, F = 2σt d sin(½(π/2 − α)) / (1 − sin(½(π/2 − α))) per metre of edge.
pub fn evans_chisel_n_per_m(rock: &Rock, depth: f64, rake: f64) -> f64 {
    let s = (0.5 * (0.5 * PI - rake)).sin();
    2.0 * rock.tensile_pa * depth * s / (1.0 - s)
}

/// Nishimatsu (1972) chisel pick: shear failure along a plane with the stress distribution
/// factor n = 11.3 − 0.18 α (α in degrees), F = 2 c d cos φ cos(ψ − α) / ((n + 1)(1 − sin(φ − α
/// + ψ))) per metre of edge, ψ the tool–rock friction angle.
pub fn nishimatsu_n_per_m(rock: &Rock, depth: f64, rake: f64, tool_friction: f64) -> f64 {
    let (phi, psi) = (rock.friction_angle(), tool_friction.atan());
    let n = 11.3 - 0.18 * rake.to_degrees();
    2.0 * rock.cohesion_pa() * depth * phi.cos() * (psi - rake).cos()
        / ((n + 1.0) * (1.0 - (phi - rake + psi).sin()))
}

/// Evans (1984) point-attack pick of cone angle θ: F = 16π σt² d² / (cos²(θ/2) σc).
pub fn evans_point_attack_n(rock: &Rock, depth: f64, cone_angle: f64) -> f64 {
    16.0 * PI * rock.tensile_pa.powi(2) * depth.powi(2)
        / ((0.5 * cone_angle).cos().powi(2) * rock.compressive_pa)
}

/// Goktan (1997), Evans' point attack with tool–rock friction ψ:
/// F = 4π σt d² sin²(θ/2 + ψ) / cos(θ/2 + ψ).
pub fn goktan_point_attack_n(rock: &Rock, depth: f64, cone_angle: f64, tool_friction: f64) -> f64 {
    let a = 0.5 * cone_angle + tool_friction.atan();
    4.0 * PI * rock.tensile_pa * depth.powi(2) * a.sin().powi(2) / a.cos()
}

/// The exponent b and prefactor a of the least-squares fit F = a·d^b (on logarithms); `None`
/// with fewer than two positive points.
pub fn power_law_fit(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if logs.len() < 2 {
        return None;
    }
    let n = logs.len() as f64;
    let (mx, my) = (
        logs.iter().map(|p| p.0).sum::<f64>() / n,
        logs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = logs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let b = sxy / sxx;
    Some((b, (my - b * mx).exp()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROCK: Rock = Rock::PAPER_SANDSTONE;

    /// Evans' chisel at α = 0: sin 45° / (1 − sin 45°) = 1 + √2, so F = 2(1 + √2) σt d.
    #[test]
    fn evans_chisel_with_a_vertical_rake_face() {
        let f = evans_chisel_n_per_m(&ROCK, 0.008, 0.0);
        let expected = 2.0 * (1.0 + 2f64.sqrt()) * 12.3e6 * 0.008;
        assert!((f - expected).abs() < 1e-9 * expected);
    }

    /// The point-attack formulas scale with d², the chisel ones with d; and Mohr–Coulomb
    /// through σc = 127.8 MPa and σt = 12.3 MPa gives φ = 55.5° and c = 19.8 MPa.
    #[test]
    fn theories_scale_with_depth_as_stated() {
        let ratio = |f: &dyn Fn(f64) -> f64| f(0.01) / f(0.005);
        let cone = 80f64.to_radians();
        assert!((ratio(&|d| evans_point_attack_n(&ROCK, d, cone)) - 4.0).abs() < 1e-9);
        assert!((ratio(&|d| goktan_point_attack_n(&ROCK, d, cone, 0.4)) - 4.0).abs() < 1e-9);
        assert!((ratio(&|d| nishimatsu_n_per_m(&ROCK, d, 0.0, 0.4)) - 2.0).abs() < 1e-9);
        assert!((ROCK.friction_angle().to_degrees() - 55.5).abs() < 0.05);
        assert!((ROCK.cohesion_pa() - 19.83e6).abs() < 0.01e6);
    }

    #[test]
    fn power_law_fit_recovers_the_exponent() {
        let points: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0].map(|d| (d, 3.0 * d * d)).to_vec();
        let (b, a) = power_law_fit(&points).unwrap();
        assert!((b - 2.0).abs() < 1e-12 && (a - 3.0).abs() < 1e-9);
        assert!(power_law_fit(&points[..1]).is_none());
    }
}
