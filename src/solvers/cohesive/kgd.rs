//! KGD (Khristianovic–Geertsma–de Klerk) plane-strain hydraulic fracture:
//! closed-form reference solutions used to validate the cohesive-zone FEM.
//!
//! # Paper formulas (PHYSICS.md §4, tags K1–K3; paper ref. \[38\])
//!
//! Incompressible fluid, impermeable medium, LEFM, no fluid lag. `G` is the
//! shear modulus, `ν` Poisson's ratio, `μ` the fluid viscosity, `Q` the
//! injection rate into **one wing** of the symmetric crack (per unit
//! thickness), `S` the confining stress and `t` the time since injection
//! started:
//!
//! - (K1) `L = 0.65 (G Q³ / (μ (1 − ν)))^{1/6} t^{2/3}` (half-length of one wing)
//! - (K2) `CMOD = 2.14 (μ (1 − ν) Q³ / G)^{1/6} t^{1/3}`
//! - (K3) `p_cm = 1.97 (G³ Q μ / ((1 − ν)³ L²))^{1/4} + S`, with `L` from (K1)
//!
//! Substituting (K1) into (K3) gives `p_cm − S ∝ (G/(1−ν))^{2/3} μ^{1/3} t^{−1/3}`,
//! independent of `Q`.
//!
//! # Cross-check: Adachi–Detournay zero-toughness solution (as in GEOS)
//!
//! GEOS's "Viscosity dominated KGD hydraulic fracture" verification
//! (`src/docs/sphinx/advancedExamples/validationStudies/hydraulicFracture/
//! kgdViscosityDominated/Example.rst` in GEOS-DEV/GEOS, citing Adachi &
//! Detournay 2002) states, with `E′ = E/(1 − ν²) = 2G/(1 − ν)` and `Q₀` the
//! total injection rate:
//!
//! - `ℓ = 0.6152 (E′ Q₀³ / (12 μ))^{1/6} t^{2/3}`
//! - `w₀² = 2.1 (12 μ Q₀ / E′)^{1/2} ℓ` (opening at the injection point = CMOD)
//! - `w₀ p₀ = 0.62 (12 μ Q₀ E′)^{1/2}` (net pressure at the injection point)
//!
//! With `Q₀ = 2Q` these become (K1)/(K2)-shaped with prefactors
//! `0.6152 (4/3)^{1/6} ≈ 0.6454` and `(2.1 · 0.6152)^{1/2} 48^{1/6} ≈ 2.1668`,
//! i.e. within 0.7 % and 1.3 % of 0.65 and 2.14. The net pressure, written in
//! the (K3) form, has prefactor ≈ 1.593 (with the one-wing `Q`) or ≈ 1.339
//! (with `Q₀`): neither reproduces 1.97, so (K3) is used as printed in the paper.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Prefactor of the crack length formula (K1).
pub const LENGTH_PREFACTOR: f64 = 0.65;
/// Prefactor of the crack mouth opening formula (K2).
pub const CMOD_PREFACTOR: f64 = 2.14;
/// Prefactor of the crack mouth pressure formula (K3).
pub const PRESSURE_PREFACTOR: f64 = 1.97;

/// Adachi–Detournay length prefactor `γ` in `ℓ = γ (E′Q₀³/(12μ))^{1/6} t^{2/3}` (GEOS docs).
pub const AD_LENGTH_PREFACTOR: f64 = 0.6152;
/// Adachi–Detournay opening prefactor `a` in `w₀² = a (12μQ₀/E′)^{1/2} ℓ` (GEOS docs).
pub const AD_OPENING_PREFACTOR: f64 = 2.1;
/// Adachi–Detournay prefactor `b` in `w₀ p₀ = b (12μQ₀E′)^{1/2}` (GEOS docs).
pub const AD_PRESSURE_PREFACTOR: f64 = 0.62;

/// Error raised for invalid KGD parameters or comparison series.
#[derive(Debug, Clone, PartialEq)]
pub enum KgdError {
    /// A physical parameter is out of range (name, value, requirement).
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// Human-readable requirement that was violated.
        requirement: &'static str,
    },
    /// A simulated series cannot be compared (explanation inside).
    InvalidSeries(String),
}

impl fmt::Display for KgdError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            KgdError::InvalidParameter {
                name,
                value,
                requirement,
            } => write!(
                f,
                "invalid KGD parameter `{name}` = {value}: must be {requirement}"
            ),
            KgdError::InvalidSeries(msg) => write!(f, "invalid KGD comparison series: {msg}"),
        }
    }
}

impl std::error::Error for KgdError {}

fn check_positive(name: &'static str, value: f64) -> Result<(), KgdError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(KgdError::InvalidParameter {
            name,
            value,
            requirement: "finite and > 0",
        })
    }
}

/// KGD analytical solution of the paper, formulas (K1)–(K3), SI units throughout.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KgdAnalytical {
    /// Shear modulus `G` \[Pa\].
    pub shear_modulus: f64,
    /// Poisson's ratio `ν` [-], in `[0, 0.5]`.
    pub poisson: f64,
    /// Fluid dynamic viscosity `μ` [Pa·s].
    pub viscosity: f64,
    /// Injection rate `Q` into one wing, per unit thickness [m²/s].
    pub injection_rate: f64,
    /// Confining stress `S` \[Pa\] (magnitude, compression positive, may be 0).
    pub confining_stress: f64,
}

impl KgdAnalytical {
    /// Builds a validated solution; see [`KgdAnalytical::validate`].
    pub fn new(
        shear_modulus: f64,
        poisson: f64,
        viscosity: f64,
        injection_rate: f64,
        confining_stress: f64,
    ) -> Result<Self, KgdError> {
        let s = Self {
            shear_modulus,
            poisson,
            viscosity,
            injection_rate,
            confining_stress,
        };
        s.validate()?;
        Ok(s)
    }

    /// Checks G, μ, Q finite and > 0, ν finite in `[0, 0.5]`, S finite and ≥ 0.
    pub fn validate(&self) -> Result<(), KgdError> {
        check_positive("shear_modulus", self.shear_modulus)?;
        check_positive("viscosity", self.viscosity)?;
        check_positive("injection_rate", self.injection_rate)?;
        if !(self.poisson.is_finite() && (0.0..=0.5).contains(&self.poisson)) {
            return Err(KgdError::InvalidParameter {
                name: "poisson",
                value: self.poisson,
                requirement: "finite and in [0, 0.5]",
            });
        }
        if !(self.confining_stress.is_finite() && self.confining_stress >= 0.0) {
            return Err(KgdError::InvalidParameter {
                name: "confining_stress",
                value: self.confining_stress,
                requirement: "finite and >= 0",
            });
        }
        Ok(())
    }

    /// Plane-strain modulus `E′ = 2G/(1 − ν)` \[Pa\].
    pub fn plane_strain_modulus(&self) -> f64 {
        2.0 * self.shear_modulus / (1.0 - self.poisson)
    }

    /// Crack (wing) length `L(t)` from (K1) \[m\]; `t ≥ 0` in seconds.
    pub fn length(&self, t: f64) -> f64 {
        let g = self.shear_modulus;
        let q = self.injection_rate;
        let base = g * q.powi(3) / (self.viscosity * (1.0 - self.poisson));
        LENGTH_PREFACTOR * base.powf(1.0 / 6.0) * t.powf(2.0 / 3.0)
    }

    /// Crack mouth opening displacement `CMOD(t)` from (K2) \[m\].
    pub fn cmod(&self, t: f64) -> f64 {
        let q = self.injection_rate;
        let base = self.viscosity * (1.0 - self.poisson) * q.powi(3) / self.shear_modulus;
        CMOD_PREFACTOR * base.powf(1.0 / 6.0) * t.powf(1.0 / 3.0)
    }

    /// Net crack mouth pressure `p_cm(t) − S` from (K3) \[Pa\]; infinite at `t = 0`.
    pub fn net_mouth_pressure(&self, t: f64) -> f64 {
        let g = self.shear_modulus;
        let l = self.length(t);
        let one_m_nu = 1.0 - self.poisson;
        let base = g.powi(3) * self.injection_rate * self.viscosity / (one_m_nu.powi(3) * l * l);
        PRESSURE_PREFACTOR * base.powf(0.25)
    }

    /// Crack mouth pressure `p_cm(t)` from (K3), including the confining stress \[Pa\].
    pub fn mouth_pressure(&self, t: f64) -> f64 {
        self.net_mouth_pressure(t) + self.confining_stress
    }

    /// Compares a simulated length series `(t_i, L_i)` against (K1) over `[t_start, t_end]`.
    pub fn compare_length(
        &self,
        times: &[f64],
        lengths: &[f64],
        t_start: f64,
        t_end: f64,
    ) -> Result<SeriesComparison, KgdError> {
        compare_series(times, lengths, t_start, t_end, |t| self.length(t))
    }

    /// Compares a simulated CMOD series `(t_i, w_i)` against (K2) over `[t_start, t_end]`.
    pub fn compare_cmod(
        &self,
        times: &[f64],
        cmods: &[f64],
        t_start: f64,
        t_end: f64,
    ) -> Result<SeriesComparison, KgdError> {
        compare_series(times, cmods, t_start, t_end, |t| self.cmod(t))
    }
}

/// Adachi–Detournay zero-toughness (viscosity-dominated) KGD solution, as stated in GEOS.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdachiDetournayKgd {
    /// Plane-strain modulus `E′ = E/(1 − ν²) = 2G/(1 − ν)` \[Pa\].
    pub plane_strain_modulus: f64,
    /// Fluid dynamic viscosity `μ` [Pa·s].
    pub viscosity: f64,
    /// Total injection rate `Q₀` (both wings), per unit thickness [m²/s].
    pub total_injection_rate: f64,
}

impl AdachiDetournayKgd {
    /// Builds a validated solution (all parameters finite and > 0).
    pub fn new(
        plane_strain_modulus: f64,
        viscosity: f64,
        total_injection_rate: f64,
    ) -> Result<Self, KgdError> {
        check_positive("plane_strain_modulus", plane_strain_modulus)?;
        check_positive("viscosity", viscosity)?;
        check_positive("total_injection_rate", total_injection_rate)?;
        Ok(Self {
            plane_strain_modulus,
            viscosity,
            total_injection_rate,
        })
    }

    /// Same physical problem as a paper [`KgdAnalytical`]: `E′ = 2G/(1−ν)`, `Q₀ = 2Q`.
    pub fn from_paper(kgd: &KgdAnalytical) -> Self {
        Self {
            plane_strain_modulus: kgd.plane_strain_modulus(),
            viscosity: kgd.viscosity,
            total_injection_rate: 2.0 * kgd.injection_rate,
        }
    }

    /// Half-length `ℓ(t) = 0.6152 (E′Q₀³/(12μ))^{1/6} t^{2/3}` \[m\].
    pub fn length(&self, t: f64) -> f64 {
        let base =
            self.plane_strain_modulus * self.total_injection_rate.powi(3) / (12.0 * self.viscosity);
        AD_LENGTH_PREFACTOR * base.powf(1.0 / 6.0) * t.powf(2.0 / 3.0)
    }

    /// Opening at the injection point `w₀ = (2.1 (12μQ₀/E′)^{1/2} ℓ)^{1/2}` \[m\].
    pub fn cmod(&self, t: f64) -> f64 {
        let ratio = 12.0 * self.viscosity * self.total_injection_rate / self.plane_strain_modulus;
        (AD_OPENING_PREFACTOR * ratio.sqrt() * self.length(t)).sqrt()
    }

    /// Net pressure at the injection point `p₀ = 0.62 (12μQ₀E′)^{1/2} / w₀` \[Pa\].
    pub fn net_pressure(&self, t: f64) -> f64 {
        let prod = 12.0 * self.viscosity * self.total_injection_rate * self.plane_strain_modulus;
        AD_PRESSURE_PREFACTOR * prod.sqrt() / self.cmod(t)
    }
}

/// Toughness-dominated (zero-viscosity, K-vertex) KGD solution, PHYSICS.md
/// (K5): ℓ = (E′Q₀t/(2√π K_IC))^{2/3}, uniform net pressure
/// p = K_IC/√(πℓ), CMOD = 4 K_IC √ℓ/(E′√π).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ToughnessKgd {
    /// Plane-strain modulus `E′` \[Pa\].
    pub plane_strain_modulus: f64,
    /// Fracture toughness `K_IC` [Pa·m^{1/2}].
    pub toughness: f64,
    /// Total injection rate `Q₀` (both wings), per unit thickness [m²/s].
    pub total_injection_rate: f64,
}

impl ToughnessKgd {
    /// Builds a validated solution (all parameters finite and > 0).
    pub fn new(
        plane_strain_modulus: f64,
        toughness: f64,
        total_injection_rate: f64,
    ) -> Result<Self, KgdError> {
        check_positive("plane_strain_modulus", plane_strain_modulus)?;
        check_positive("toughness", toughness)?;
        check_positive("total_injection_rate", total_injection_rate)?;
        Ok(Self {
            plane_strain_modulus,
            toughness,
            total_injection_rate,
        })
    }

    /// Half-length ℓ(t) (K5) \[m\].
    pub fn length(&self, t: f64) -> f64 {
        let base = self.plane_strain_modulus * self.total_injection_rate * t
            / (2.0 * std::f64::consts::PI.sqrt() * self.toughness);
        base.powf(2.0 / 3.0)
    }

    /// Uniform net pressure K_IC/√(πℓ) \[Pa\].
    pub fn net_pressure(&self, t: f64) -> f64 {
        self.toughness / (std::f64::consts::PI * self.length(t)).sqrt()
    }

    /// Mouth opening 4 K_IC √ℓ/(E′√π) \[m\].
    pub fn cmod(&self, t: f64) -> f64 {
        4.0 * self.toughness * self.length(t).sqrt()
            / (self.plane_strain_modulus * std::f64::consts::PI.sqrt())
    }
}

/// Prefactors of the Adachi–Detournay solution rewritten in the paper's (K1)–(K3) form.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EquivalentPrefactors {
    /// (K1)-form length prefactor, `0.6152 (4/3)^{1/6}` (paper: 0.65).
    pub length: f64,
    /// (K2)-form CMOD prefactor, `(2.1·0.6152)^{1/2} 48^{1/6}` (paper: 2.14).
    pub cmod: f64,
    /// (K3)-form pressure prefactor with the one-wing rate `Q` (paper: 1.97).
    pub pressure_one_wing_rate: f64,
    /// (K3)-form pressure prefactor with the total rate `Q₀` substituted for `Q`.
    pub pressure_total_rate: f64,
}

/// Closed-form (K1)–(K3)-shaped prefactors implied by the Adachi–Detournay solution with `Q₀ = 2Q`.
pub fn adachi_detournay_equivalent_prefactors() -> EquivalentPrefactors {
    let c_len = AD_LENGTH_PREFACTOR;
    // w₀ = c_w (12μQ₀³/E′)^{1/6} t^{1/3}, with c_w = (2.1 γ)^{1/2}.
    let c_w = (AD_OPENING_PREFACTOR * c_len).sqrt();
    // p₀ = (0.62/c_w) (12μ)^{1/3} E′^{2/3} t^{−1/3}; (K3) base with L = ℓ and rate Q_x is
    // E′^{2/3} μ^{1/3} t^{−1/3} (Q_x/Q₀)^{1/4} 12^{1/12} 8^{−1/4} γ^{−1/2}.
    let p_total = AD_PRESSURE_PREFACTOR / c_w * 12f64.powf(0.25) * 8f64.powf(0.25) * c_len.sqrt();
    EquivalentPrefactors {
        length: c_len * (4.0f64 / 3.0).powf(1.0 / 6.0),
        cmod: c_w * 48f64.powf(1.0 / 6.0),
        pressure_one_wing_rate: p_total * 2f64.powf(0.25),
        pressure_total_rate: p_total,
    }
}

/// Result of comparing a simulated series with an analytical power law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeriesComparison {
    /// Number of samples inside the window that were used.
    pub samples: usize,
    /// Maximum of `|sim − ref| / ref` over the window.
    pub max_relative_error: f64,
    /// Root mean square of `(sim − ref) / ref` over the window.
    pub rms_relative_error: f64,
    /// Exponent `β` of the least-squares fit `ln sim = ln C + β ln t`.
    pub fitted_exponent: f64,
    /// Coefficient `C` of the same fit (`sim ≈ C t^β`).
    pub fitted_prefactor: f64,
}

fn compare_series(
    times: &[f64],
    values: &[f64],
    t_start: f64,
    t_end: f64,
    reference: impl Fn(f64) -> f64,
) -> Result<SeriesComparison, KgdError> {
    let bad = |m: String| Err(KgdError::InvalidSeries(m));
    if times.len() != values.len() {
        return bad(format!("{} times but {} values", times.len(), values.len()));
    }
    if !(t_start.is_finite() && t_end.is_finite() && t_start < t_end) {
        return bad(format!(
            "window [{t_start}, {t_end}] must be finite with start < end"
        ));
    }
    let mut n = 0usize;
    let (mut max_err, mut sq_err) = (0.0f64, 0.0f64);
    let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
    for (i, (&t, &v)) in times.iter().zip(values).enumerate() {
        if !t.is_finite() || !v.is_finite() {
            return bad(format!(
                "non-finite sample at index {i}: t = {t}, value = {v}"
            ));
        }
        if t < t_start || t > t_end || t <= 0.0 {
            continue;
        }
        if v <= 0.0 {
            return bad(format!(
                "value {v} at index {i} (t = {t}) must be > 0 for the log-log fit"
            ));
        }
        let r = reference(t);
        let e = (v - r) / r;
        max_err = max_err.max(e.abs());
        sq_err += e * e;
        let (x, y) = (t.ln(), v.ln());
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        n += 1;
    }
    if n < 2 {
        return bad(format!(
            "only {n} sample(s) with t > 0 in window [{t_start}, {t_end}]; need at least 2"
        ));
    }
    let nf = n as f64;
    let var = sxx - sx * sx / nf;
    if var <= 1e-300 {
        return bad("all samples in the window share the same time".to_string());
    }
    let beta = (sxy - sx * sy / nf) / var;
    let ln_c = (sy - beta * sx) / nf;
    Ok(SeriesComparison {
        samples: n,
        max_relative_error: max_err,
        rms_relative_error: (sq_err / nf).sqrt(),
        fitted_exponent: beta,
        fitted_prefactor: ln_c.exp(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> KgdAnalytical {
        // Sandstone-like rock, water, Q = 1e-4 m²/s per wing, S = 5 MPa.
        KgdAnalytical::new(6.0e9, 0.2, 1.0e-3, 1.0e-4, 5.0e6).unwrap()
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        ((a - b) / b).abs() <= rel
    }

    #[test]
    fn unit_parameters_give_prefactors() {
        let k = KgdAnalytical::new(1.0, 0.0, 1.0, 1.0, 0.0).unwrap();
        assert!(close(k.length(1.0), 0.65, 1e-14));
        assert!(close(k.cmod(1.0), 2.14, 1e-14));
        let expected = 1.97 * (1.0f64 / (0.65 * 0.65)).powf(0.25);
        assert!(close(k.mouth_pressure(1.0), expected, 1e-14));
        assert_eq!(k.length(0.0), 0.0);
    }

    #[test]
    fn confining_stress_is_additive() {
        let k = base();
        let mut k0 = k;
        k0.confining_stress = 0.0;
        let t = 3.0;
        assert!(close(
            k.mouth_pressure(t) - k0.mouth_pressure(t),
            5.0e6,
            1e-12
        ));
        assert_eq!(k0.mouth_pressure(t), k.net_mouth_pressure(t));
    }

    #[test]
    fn validation_rejects_bad_parameters() {
        let cases = [
            (
                KgdAnalytical::new(-1.0, 0.2, 1e-3, 1e-4, 0.0),
                "shear_modulus",
            ),
            (
                KgdAnalytical::new(f64::NAN, 0.2, 1e-3, 1e-4, 0.0),
                "shear_modulus",
            ),
            (KgdAnalytical::new(1e9, 0.6, 1e-3, 1e-4, 0.0), "poisson"),
            (KgdAnalytical::new(1e9, -0.1, 1e-3, 1e-4, 0.0), "poisson"),
            (KgdAnalytical::new(1e9, 0.2, 0.0, 1e-4, 0.0), "viscosity"),
            (
                KgdAnalytical::new(1e9, 0.2, 1e-3, f64::INFINITY, 0.0),
                "injection_rate",
            ),
            (
                KgdAnalytical::new(1e9, 0.2, 1e-3, 1e-4, -1.0),
                "confining_stress",
            ),
            (
                KgdAnalytical::new(1e9, 0.2, 1e-3, 1e-4, f64::NAN),
                "confining_stress",
            ),
        ];
        for (res, name) in cases {
            let msg = res.unwrap_err().to_string();
            assert!(msg.contains(name), "{msg}");
            assert!(msg.contains("must be"), "{msg}");
        }
        assert!(KgdAnalytical::new(1e9, 0.0, 1e-3, 1e-4, 0.0).is_ok());
        assert!(KgdAnalytical::new(1e9, 0.5, 1e-3, 1e-4, 0.0).is_ok());
        assert!(AdachiDetournayKgd::new(1e9, 0.0, 1.0).is_err());
    }

    #[test]
    fn dimensional_scaling() {
        let k = base();
        let t = 2.5;
        let (l, w, p) = (k.length(t), k.cmod(t), k.net_mouth_pressure(t));
        let two = 2f64;

        let mut kq = k;
        kq.injection_rate *= 2.0;
        assert!(close(kq.length(t) / l, two.sqrt(), 1e-12));
        assert!(close(kq.cmod(t) / w, two.sqrt(), 1e-12));
        assert!(close(kq.net_mouth_pressure(t) / p, 1.0, 1e-12));

        let mut kg = k;
        kg.shear_modulus *= 2.0;
        assert!(close(kg.length(t) / l, two.powf(1.0 / 6.0), 1e-12));
        assert!(close(kg.cmod(t) / w, two.powf(-1.0 / 6.0), 1e-12));
        assert!(close(
            kg.net_mouth_pressure(t) / p,
            two.powf(2.0 / 3.0),
            1e-12
        ));

        let mut km = k;
        km.viscosity *= 2.0;
        assert!(close(km.length(t) / l, two.powf(-1.0 / 6.0), 1e-12));
        assert!(close(km.cmod(t) / w, two.powf(1.0 / 6.0), 1e-12));
        assert!(close(
            km.net_mouth_pressure(t) / p,
            two.powf(1.0 / 3.0),
            1e-12
        ));

        // ν enters only through G/(1−ν): ν = 0.5 with G equals ν = 0 with 2G.
        let mut kn = k;
        kn.poisson = 0.5;
        let mut kn0 = k;
        kn0.poisson = 0.0;
        kn0.shear_modulus *= 2.0;
        assert!(close(kn.length(t), kn0.length(t), 1e-12));
        assert!(close(kn.cmod(t), kn0.cmod(t), 1e-12));
        assert!(close(
            kn.net_mouth_pressure(t),
            kn0.net_mouth_pressure(t),
            1e-12
        ));
    }

    #[test]
    fn time_exponents() {
        let k = base();
        let t = 1.7;
        assert!(close(k.length(8.0 * t) / k.length(t), 4.0, 1e-12));
        assert!(close(k.cmod(8.0 * t) / k.cmod(t), 2.0, 1e-12));
        assert!(close(
            k.net_mouth_pressure(8.0 * t) / k.net_mouth_pressure(t),
            0.5,
            1e-12
        ));
    }

    #[test]
    fn mouth_pressure_decreases_as_t_to_minus_one_third() {
        let k = base();
        let times: Vec<f64> = (1..=50).map(|i| 0.2 * i as f64).collect();
        let p: Vec<f64> = times.iter().map(|&t| k.mouth_pressure(t)).collect();
        assert!(p.windows(2).all(|w| w[1] < w[0]));
        assert!(p.iter().all(|&x| x > k.confining_stress));
        // Fit the net pressure: exponent −1/3.
        let net: Vec<f64> = p.iter().map(|x| x - k.confining_stress).collect();
        let fit = compare_series(&times, &net, 0.0, 100.0, |t| k.net_mouth_pressure(t)).unwrap();
        assert!((fit.fitted_exponent + 1.0 / 3.0).abs() < 1e-9);
        assert!(fit.max_relative_error < 1e-9);
    }

    #[test]
    fn adachi_detournay_cross_check() {
        let pf = adachi_detournay_equivalent_prefactors();
        // PHYSICS.md claims 0.645 and 2.167.
        assert!((pf.length - 0.645).abs() < 5e-4, "{}", pf.length);
        assert!((pf.cmod - 2.167).abs() < 5e-4, "{}", pf.cmod);
        // Within 1 % and 1.5 % of the paper's 0.65 and 2.14.
        assert!(close(pf.length, LENGTH_PREFACTOR, 0.01));
        assert!(close(pf.cmod, CMOD_PREFACTOR, 0.015));
        // Pressure does not reproduce 1.97 under either rate convention.
        assert!((pf.pressure_one_wing_rate - 1.593).abs() < 1e-3);
        assert!((pf.pressure_total_rate - 1.339).abs() < 1e-3);
        assert!(!close(pf.pressure_one_wing_rate, PRESSURE_PREFACTOR, 0.15));
        assert!(!close(pf.pressure_total_rate, PRESSURE_PREFACTOR, 0.15));

        // Numerical check of the closed forms by direct evaluation, several parameter sets.
        for (g, nu, mu, q) in [
            (6.0e9f64, 0.2f64, 1.0e-3f64, 1.0e-4f64),
            (1.0, 0.0, 1.0, 1.0),
            (3.0e10, 0.45, 0.1, 2.0e-3),
        ] {
            let k = KgdAnalytical::new(g, nu, mu, q, 0.0).unwrap();
            let ad = AdachiDetournayKgd::from_paper(&k);
            assert!(close(ad.plane_strain_modulus, 2.0 * g / (1.0 - nu), 1e-14));
            for t in [0.01f64, 1.0, 300.0] {
                let l_shape =
                    (g * q.powi(3) / (mu * (1.0 - nu))).powf(1.0 / 6.0) * t.powf(2.0 / 3.0);
                let w_shape = (mu * (1.0 - nu) * q.powi(3) / g).powf(1.0 / 6.0) * t.powf(1.0 / 3.0);
                assert!(close(ad.length(t) / l_shape, pf.length, 1e-12));
                assert!(close(ad.cmod(t) / w_shape, pf.cmod, 1e-12));
                let l = ad.length(t);
                let base_q = (g.powi(3) * q * mu / ((1.0 - nu).powi(3) * l * l)).powf(0.25);
                let base_q0 = (g.powi(3) * 2.0 * q * mu / ((1.0 - nu).powi(3) * l * l)).powf(0.25);
                assert!(close(
                    ad.net_pressure(t) / base_q,
                    pf.pressure_one_wing_rate,
                    1e-12
                ));
                assert!(close(
                    ad.net_pressure(t) / base_q0,
                    pf.pressure_total_rate,
                    1e-12
                ));
                // Paper vs Adachi–Detournay: length and CMOD agree to < 1.5 %.
                assert!(close(k.length(t), ad.length(t), 0.01));
                assert!(close(k.cmod(t), ad.cmod(t), 0.015));
            }
        }
    }

    /// K5's two forms agree: (E′Q₀t/(2√π K_IC))^{2/3} = 0.9324 (E′Q₀t/K′)^{2/3}
    /// with K′ = 4(2/π)^{1/2} K_IC (0.9324 is rounded: 5·10⁻⁵), and the
    /// volume balance of the elliptic LEFM crack, 2·(π/4)·CMOD·ℓ = Q₀t, holds.
    #[test]
    fn toughness_vertex_forms_and_volume() {
        let k = ToughnessKgd::new(1.2e10, 2.0e6, 1e-4).unwrap();
        let kp = 4.0 * (2.0 / std::f64::consts::PI).sqrt() * 2.0e6;
        for t in [0.5, 7.0, 30.0] {
            let alt = 0.9324 * (1.2e10 * 1e-4 * t / kp).powf(2.0 / 3.0);
            assert!(close(k.length(t), alt, 5e-5), "{} vs {alt}", k.length(t));
            let volume = 2.0 * std::f64::consts::FRAC_PI_4 * k.cmod(t) * k.length(t);
            assert!(close(volume, 1e-4 * t, 1e-12), "{volume}");
        }
        assert!(ToughnessKgd::new(1.0, 0.0, 1.0).is_err());
    }

    #[test]
    fn compare_exact_series() {
        let k = base();
        let times: Vec<f64> = (0..=100).map(|i| 0.1 * i as f64).collect();
        let l: Vec<f64> = times.iter().map(|&t| k.length(t)).collect();
        let c = k.compare_length(&times, &l, 1.0, 10.0).unwrap();
        assert_eq!(c.samples, 91);
        assert!(c.max_relative_error < 1e-12);
        assert!(c.rms_relative_error < 1e-12);
        assert!((c.fitted_exponent - 2.0 / 3.0).abs() < 1e-10);
        assert!(close(c.fitted_prefactor, k.length(1.0), 1e-10));
        // t = 0 is skipped even if inside the window.
        let c0 = k.compare_length(&times, &l, 0.0, 10.0).unwrap();
        assert_eq!(c0.samples, 100);
    }

    #[test]
    fn compare_biased_and_wrong_exponent_series() {
        let k = base();
        let times: Vec<f64> = (1..=200).map(|i| 0.05 * i as f64).collect();
        // Constant 5 % overshoot: errors 0.05, exponent still 2/3.
        let biased: Vec<f64> = times.iter().map(|&t| 1.05 * k.length(t)).collect();
        let c = k.compare_length(&times, &biased, 0.0, 20.0).unwrap();
        assert!((c.max_relative_error - 0.05).abs() < 1e-12);
        assert!((c.rms_relative_error - 0.05).abs() < 1e-12);
        assert!((c.fitted_exponent - 2.0 / 3.0).abs() < 1e-10);
        // Alternating ±3 %: max 0.03, rms 0.03.
        let alt: Vec<f64> = times
            .iter()
            .enumerate()
            .map(|(i, &t)| k.length(t) * if i % 2 == 0 { 1.03 } else { 0.97 })
            .collect();
        let c = k.compare_length(&times, &alt, 0.0, 20.0).unwrap();
        assert!((c.max_relative_error - 0.03).abs() < 1e-12);
        assert!((c.rms_relative_error - 0.03).abs() < 1e-12);
        // A t^0.6 series is detected.
        let wrong: Vec<f64> = times.iter().map(|&t| 3.0 * t.powf(0.6)).collect();
        let c = k.compare_length(&times, &wrong, 0.0, 20.0).unwrap();
        assert!((c.fitted_exponent - 0.6).abs() < 1e-10);
        assert!(close(c.fitted_prefactor, 3.0, 1e-10));
        // CMOD comparison: exponent 1/3.
        let w: Vec<f64> = times.iter().map(|&t| k.cmod(t)).collect();
        let c = k.compare_cmod(&times, &w, 0.0, 20.0).unwrap();
        assert!((c.fitted_exponent - 1.0 / 3.0).abs() < 1e-10);
    }

    #[test]
    fn compare_rejects_bad_series() {
        let k = base();
        let t = [1.0, 2.0, 3.0];
        let l = [1.0, 2.0, 3.0];
        let msg = |r: Result<SeriesComparison, KgdError>| r.unwrap_err().to_string();
        assert!(msg(k.compare_length(&t, &l[..2], 0.0, 5.0)).contains("3 times but 2 values"));
        assert!(msg(k.compare_length(&t, &l, 5.0, 1.0)).contains("window"));
        assert!(msg(k.compare_length(&t, &l, 2.5, 2.9)).contains("only 0 sample"));
        assert!(msg(k.compare_length(&t, &[1.0, f64::NAN, 3.0], 0.0, 5.0)).contains("non-finite"));
        assert!(msg(k.compare_length(&t, &[1.0, 0.0, 3.0], 0.0, 5.0)).contains("must be > 0"));
        assert!(msg(k.compare_length(&[2.0, 2.0], &[1.0, 1.0], 0.0, 5.0)).contains("same time"));
    }
}
