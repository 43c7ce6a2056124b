//! Single-sided amplitude spectrum of a sampled signal (e.g. the crack-mouth
//! pressure of the dynamic runs), with peak picking and CSV output.
//!
//! # Equations
//!
//! Only samples with `t_i ≥ onset` are used (`N` of them). If the sampling is
//! not uniform, i.e. `max_i |Δt_i − Δt̄| / Δt̄ > 1e-6` with
//! `Δt̄ = (t_{N−1} − t_0)/(N − 1)`, the signal is linearly interpolated onto the
//! uniform grid `t_0 + n Δt̄`, `n = 0..N−1` (and [`Spectrum::resampled`] is set).
//!
//! With `x_n` the (optionally mean-removed) samples, `w_n` the window
//! (periodic Hann: `w_n = ½(1 − cos(2πn/N))`, or rectangular `w_n = 1`) and
//! `M ≥ N` the FFT length (`M = N`, or the next power of two when
//! zero-padding),
//!
//! - `X_k = Σ_{n=0}^{N−1} w_n x_n e^{−2πi kn/M}`, `f_k = k / (M Δt̄)`, `k = 0..⌊M/2⌋`
//! - `A_k = c_k |X_k| / Σ_n w_n`, with `c_k = 1` for `k = 0` and (even `M`)
//!   `k = M/2`, and `c_k = 2` otherwise.
//!
//! Dividing by `Σ w_n = N · CG` (coherent gain `CG`, ½ for Hann) makes a sine
//! `A sin(2π f_k t)` at a bin frequency give `A_k = A`.
//!
//! Peaks are interior local maxima of `A_k`; the peak frequency is refined by a
//! parabola through `(a, b, c) = ln A` at bins `k−1, k, k+1` (linear `A` when a
//! neighbour is zero): `δ = ½ (a − c)/(a − 2b + c)`, `f = (k + δ) Δf`. The peak
//! amplitude corrects the scalloping loss with the window's main-lobe kernel
//! at the offset `x = δ M/N` in units of `1/(N Δt)`: `A = A_k / W(x)`, with
//! `W(x) = sinc x` (rectangular) or `W(x) = sinc x / (1 − x²)` (Hann),
//! `sinc x = sin(πx)/(πx)`. The log-parabola suits the Hann main lobe (bias
//! ≲ 0.02 bin); with the rectangular window off-bin tones are biased (up to
//! ≈ 0.16 bin and −14 % amplitude at 0.35 bin off), so use Hann or zero-padding
//! for peak picking.

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::io::{self, Write};

/// Minimum number of samples after the onset accepted by [`amplitude_spectrum`].
pub const MIN_SAMPLES: usize = 8;
/// Relative Δt deviation above which the signal is resampled onto a uniform grid.
pub const UNIFORMITY_TOLERANCE: f64 = 1e-6;

/// Tapering window applied before the FFT.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Window {
    /// Periodic Hann window `½(1 − cos(2πn/N))`, coherent gain ½ (default).
    #[default]
    Hann,
    /// No tapering (`w_n = 1`), the "none" option.
    Rectangular,
}

impl Window {
    /// Normalised main-lobe response `W(x)` at `x` bins (of `1/(NΔt)`) off a tone, `|x| < 1`.
    pub fn kernel(self, x: f64) -> f64 {
        let sinc = if x.abs() < 1e-12 {
            1.0
        } else {
            (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
        };
        match self {
            Window::Rectangular => sinc,
            Window::Hann => sinc / (1.0 - x * x),
        }
    }

    fn weights(self, n: usize) -> Vec<f64> {
        match self {
            Window::Rectangular => vec![1.0; n],
            Window::Hann => {
                let denom = n as f64;
                (0..n)
                    .map(|i| 0.5 * (1.0 - (2.0 * std::f64::consts::PI * i as f64 / denom).cos()))
                    .collect()
            }
        }
    }
}

/// Options of [`amplitude_spectrum`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpectrumOptions {
    /// Subtract the mean of the used samples before windowing (default `true`).
    pub remove_mean: bool,
    /// Subtract the least-squares straight line through the used samples
    /// before windowing (default `false`; implies removing the mean). Use it
    /// for a signal that still drifts, e.g. a pressure building up.
    pub detrend: bool,
    /// Window applied to the samples (default [`Window::Hann`]).
    pub window: Window,
    /// Zero-pad to the next power of two ≥ N (default `false`).
    pub zero_pad: bool,
}

impl Default for SpectrumOptions {
    fn default() -> Self {
        Self {
            remove_mean: true,
            detrend: false,
            window: Window::Hann,
            zero_pad: false,
        }
    }
}

/// Error raised by [`amplitude_spectrum`].
#[derive(Debug, Clone, PartialEq)]
pub enum SpectrumError {
    /// `times` and `values` differ in length.
    LengthMismatch {
        /// Number of times.
        times: usize,
        /// Number of values.
        values: usize,
    },
    /// A time, value or the onset is NaN or infinite.
    NonFinite {
        /// Which input ("time", "value" or "onset").
        what: &'static str,
        /// Index of the offending sample (0 for the onset).
        index: usize,
    },
    /// `times[index] <= times[index − 1]`.
    NonIncreasingTimes {
        /// Index of the first sample that does not increase.
        index: usize,
    },
    /// Fewer than [`MIN_SAMPLES`] samples at or after the onset.
    TooFewSamples {
        /// Number of samples found at or after the onset.
        found: usize,
    },
}

impl fmt::Display for SpectrumError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SpectrumError::LengthMismatch { times, values } => {
                write!(f, "spectrum: {times} times but {values} values")
            }
            SpectrumError::NonFinite { what, index } => {
                write!(f, "spectrum: non-finite {what} at index {index}")
            }
            SpectrumError::NonIncreasingTimes { index } => write!(
                f,
                "spectrum: times must be strictly increasing, but times[{index}] <= times[{}]",
                index - 1
            ),
            SpectrumError::TooFewSamples { found } => write!(
                f,
                "spectrum: only {found} samples at or after the onset, need at least {MIN_SAMPLES}"
            ),
        }
    }
}

impl std::error::Error for SpectrumError {}

/// Single-sided amplitude spectrum (see the module docs for the normalisation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Spectrum {
    /// Bin frequencies `f_k = k/(M Δt)` \[Hz\], from 0 to Nyquist.
    pub frequencies: Vec<f64>,
    /// Single-sided amplitudes `A_k`, in the units of the signal.
    pub amplitudes: Vec<f64>,
    /// Uniform sample interval `Δt` used for the FFT \[s\].
    pub sample_interval: f64,
    /// Number of signal samples used (after the onset, before zero-padding).
    pub samples: usize,
    /// Window that was applied.
    pub window: Window,
    /// Whether the input was linearly resampled onto a uniform grid.
    pub resampled: bool,
}

/// A spectral peak returned by [`Spectrum::peaks`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Index of the local-maximum bin.
    pub bin: usize,
    /// Parabolically interpolated peak frequency \[Hz\].
    pub frequency: f64,
    /// Peak amplitude corrected for scalloping at the interpolated frequency.
    pub amplitude: f64,
    /// Amplitude of the local-maximum bin itself.
    pub bin_amplitude: f64,
}

impl Spectrum {
    /// Frequency resolution `Δf = 1/(M Δt)` \[Hz\].
    pub fn bin_width(&self) -> f64 {
        self.frequencies[1] - self.frequencies[0]
    }

    /// The `n` largest interior local maxima, at least `min_separation_hz` apart, largest first.
    pub fn peaks(&self, n: usize, min_separation_hz: f64) -> Vec<Peak> {
        let a = &self.amplitudes;
        let df = self.bin_width();
        // FFT length M and the padding ratio N/M.
        let m = (1.0 / (df * self.sample_interval)).round();
        let ratio = self.samples as f64 / m;
        let mut candidates: Vec<Peak> = (1..a.len().saturating_sub(1))
            .filter(|&k| a[k] > a[k - 1] && a[k] >= a[k + 1])
            .map(|k| {
                let delta = interpolate(a[k - 1], a[k], a[k + 1]);
                Peak {
                    bin: k,
                    frequency: (k as f64 + delta) * df,
                    amplitude: a[k] / self.window.kernel(delta * ratio),
                    bin_amplitude: a[k],
                }
            })
            .collect();
        candidates.sort_by(|p, q| q.bin_amplitude.total_cmp(&p.bin_amplitude));
        let mut out: Vec<Peak> = Vec::with_capacity(n);
        for p in candidates {
            if out.len() >= n {
                break;
            }
            if out
                .iter()
                .all(|q| (q.frequency - p.frequency).abs() >= min_separation_hz)
            {
                out.push(p);
            }
        }
        out
    }
}

/// Vertex offset of the parabola through (−1, a), (0, b), (1, c) on ln A (linear A if any is ≤ 0).
fn interpolate(a: f64, b: f64, c: f64) -> f64 {
    let offset = |a: f64, b: f64, c: f64| {
        let den = a - 2.0 * b + c;
        if den.abs() < f64::MIN_POSITIVE {
            0.0
        } else {
            (0.5 * (a - c) / den).clamp(-0.5, 0.5)
        }
    };
    if a > 0.0 && b > 0.0 && c > 0.0 {
        offset(a.ln(), b.ln(), c.ln())
    } else {
        offset(a, b, c)
    }
}

/// Amplitude spectrum of `values(times)` using the samples with `t ≥ onset`.
pub fn amplitude_spectrum(
    times: &[f64],
    values: &[f64],
    onset: f64,
    options: &SpectrumOptions,
) -> Result<Spectrum, SpectrumError> {
    if times.len() != values.len() {
        return Err(SpectrumError::LengthMismatch {
            times: times.len(),
            values: values.len(),
        });
    }
    if onset.is_nan() {
        return Err(SpectrumError::NonFinite {
            what: "onset",
            index: 0,
        });
    }
    for (i, (&t, &v)) in times.iter().zip(values).enumerate() {
        if !t.is_finite() {
            return Err(SpectrumError::NonFinite {
                what: "time",
                index: i,
            });
        }
        if !v.is_finite() {
            return Err(SpectrumError::NonFinite {
                what: "value",
                index: i,
            });
        }
        if i > 0 && t <= times[i - 1] {
            return Err(SpectrumError::NonIncreasingTimes { index: i });
        }
    }
    let start = times.partition_point(|&t| t < onset);
    let (ts, vs) = (&times[start..], &values[start..]);
    let n = ts.len();
    if n < MIN_SAMPLES {
        return Err(SpectrumError::TooFewSamples { found: n });
    }

    let dt = (ts[n - 1] - ts[0]) / (n - 1) as f64;
    let max_dev = ts
        .windows(2)
        .map(|w| ((w[1] - w[0]) - dt).abs() / dt)
        .fold(0.0f64, f64::max);
    let resampled = max_dev > UNIFORMITY_TOLERANCE;
    let mut x: Vec<f64> = if resampled {
        resample_linear(ts, vs, dt)
    } else {
        vs.to_vec()
    };

    if options.detrend {
        // Least squares on the uniform grid t_k = k: slope Σ(k − k̄)(x − x̄)/Σ(k − k̄)².
        let kbar = (n - 1) as f64 / 2.0;
        let mean = x.iter().sum::<f64>() / n as f64;
        let (sxy, sxx) = x.iter().enumerate().fold((0.0, 0.0), |(a, b), (k, v)| {
            let d = k as f64 - kbar;
            (a + d * (v - mean), b + d * d)
        });
        let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
        x.iter_mut()
            .enumerate()
            .for_each(|(k, v)| *v -= mean + slope * (k as f64 - kbar));
    } else if options.remove_mean {
        let mean = x.iter().sum::<f64>() / n as f64;
        x.iter_mut().for_each(|v| *v -= mean);
    }
    let w = options.window.weights(n);
    let wsum: f64 = w.iter().sum();

    let m = if options.zero_pad {
        n.next_power_of_two()
    } else {
        n
    };
    let mut buf: Vec<Complex<f64>> = x
        .iter()
        .zip(&w)
        .map(|(v, wi)| Complex::new(v * wi, 0.0))
        .chain(std::iter::repeat_n(Complex::new(0.0, 0.0), m - n))
        .collect();
    FftPlanner::<f64>::new()
        .plan_fft_forward(m)
        .process(&mut buf);

    let bins = m / 2 + 1;
    let df = 1.0 / (m as f64 * dt);
    let frequencies = (0..bins).map(|k| k as f64 * df).collect();
    let amplitudes = (0..bins)
        .map(|k| {
            let single = if k == 0 || (m % 2 == 0 && k == m / 2) {
                1.0
            } else {
                2.0
            };
            single * buf[k].norm() / wsum
        })
        .collect();

    Ok(Spectrum {
        frequencies,
        amplitudes,
        sample_interval: dt,
        samples: n,
        window: options.window,
        resampled,
    })
}

/// Linear interpolation of `(ts, vs)` onto `ts[0] + i dt`, `i = 0..ts.len()`.
fn resample_linear(ts: &[f64], vs: &[f64], dt: f64) -> Vec<f64> {
    let n = ts.len();
    let mut j = 0usize;
    (0..n)
        .map(|i| {
            if i == n - 1 {
                return vs[n - 1];
            }
            let t = ts[0] + i as f64 * dt;
            while j + 2 < n && ts[j + 1] < t {
                j += 1;
            }
            let s = ((t - ts[j]) / (ts[j + 1] - ts[j])).clamp(0.0, 1.0);
            vs[j] + s * (vs[j + 1] - vs[j])
        })
        .collect()
}

/// Writes the spectrum as CSV with header `frequency,amplitude`, one bin per line.
pub fn write_spectrum_csv(spectrum: &Spectrum, out: &mut impl Write) -> io::Result<()> {
    writeln!(out, "frequency,amplitude")?;
    for (f, a) in spectrum.frequencies.iter().zip(&spectrum.amplitudes) {
        writeln!(out, "{f},{a}")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const DT: f64 = 1e-6;

    /// 5 ms at 1 µs: 5000 samples, bin width 200 Hz.
    fn three_tones() -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..5000).map(|i| i as f64 * DT).collect();
        let v = t
            .iter()
            .map(|&t| {
                (2.0 * PI * 2e3 * t).sin()
                    + 0.5 * (2.0 * PI * 12e3 * t).sin()
                    + 0.25 * (2.0 * PI * 18e3 * t).sin()
            })
            .collect();
        (t, v)
    }

    fn check_three_tones(s: &Spectrum, on_bin: bool) {
        let df = s.bin_width();
        let peaks = s.peaks(3, 1000.0);
        assert_eq!(peaks.len(), 3);
        for (p, (f, a)) in peaks.iter().zip([(2e3, 1.0), (12e3, 0.5), (18e3, 0.25)]) {
            assert!((s.frequencies[p.bin] - f).abs() <= df, "{p:?}");
            assert!((p.frequency - f).abs() <= 0.1 * df, "{p:?}");
            assert!((p.amplitude - a).abs() <= 0.02 * a, "{p:?}");
            if on_bin {
                assert!((p.bin_amplitude - a).abs() <= 1e-6 * a, "{p:?}");
            }
        }
    }

    #[test]
    fn three_tones_hann() {
        // All three tones sit on bin centres (multiples of 200 Hz), so with
        // the periodic Hann window and the coherent-gain correction the bin
        // amplitude is exact up to round-off (checked to 1e-6 below). The
        // 2 % tolerance on the reported peak amplitude covers the off-bin
        // cases (zero-padded run: tones up to half a padded bin off, where
        // the log-parabola offset error of ~0.01 bin leaves < 0.1 % after
        // the kernel correction) and still catches a missing factor 2
        // (single-sided) or ½ (coherent gain).
        let (t, v) = three_tones();
        let s = amplitude_spectrum(&t, &v, 0.0, &SpectrumOptions::default()).unwrap();
        assert_eq!(s.samples, 5000);
        assert!(!s.resampled);
        assert_eq!(s.window, Window::Hann);
        assert!((s.bin_width() - 200.0).abs() < 1e-6);
        assert!((s.sample_interval - DT).abs() < 1e-15);
        assert_eq!(s.frequencies.len(), 2501);
        assert!((s.frequencies.last().unwrap() - 500e3).abs() < 1e-3);
        check_three_tones(&s, true);
        // Peak picking honours the separation and the count.
        assert_eq!(s.peaks(1, 0.0)[0].bin, 10);
        assert!(s.peaks(10, 1e6).len() == 1);
    }

    #[test]
    fn three_tones_rectangular_and_zero_padded() {
        let (t, v) = three_tones();
        let rect = SpectrumOptions {
            window: Window::Rectangular,
            ..Default::default()
        };
        let s = amplitude_spectrum(&t, &v, 0.0, &rect).unwrap();
        for (k, a) in [(10, 1.0), (60, 0.5), (90, 0.25)] {
            assert!(
                (s.amplitudes[k] - a).abs() < 1e-9,
                "{k}: {}",
                s.amplitudes[k]
            );
        }
        // Zero-padding to 8192: tones fall between bins; the log-parabola
        // recovers frequency and amplitude.
        let padded = SpectrumOptions {
            zero_pad: true,
            ..Default::default()
        };
        let s = amplitude_spectrum(&t, &v, 0.0, &padded).unwrap();
        assert_eq!(s.frequencies.len(), 4097);
        assert!((s.bin_width() - 1.0 / (8192.0 * DT)).abs() < 1e-9);
        check_three_tones(&s, false);
    }

    #[test]
    fn off_bin_tone_is_interpolated() {
        // 12.33 kHz with a 200 Hz bin: 0.35 bin off the nearest centre (bin 62).
        let t: Vec<f64> = (0..5000).map(|i| i as f64 * DT).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|&t| 0.8 * (2.0 * PI * 12.33e3 * t).sin())
            .collect();
        let s = amplitude_spectrum(&t, &v, 0.0, &SpectrumOptions::default()).unwrap();
        let p = s.peaks(1, 0.0)[0];
        assert!((p.frequency - 12.33e3).abs() < 0.1 * s.bin_width(), "{p:?}");
        // Raw bin shows Hann scalloping loss (W(0.35) ≈ 0.924); the kernel correction undoes it.
        assert!(p.bin_amplitude < 0.8 * 0.95);
        assert!((p.amplitude - 0.8).abs() < 0.01 * 0.8, "{p:?}");
        // Worst case, half a bin off (W(0.5) = 0.849).
        let v: Vec<f64> = t
            .iter()
            .map(|&t| 0.8 * (2.0 * PI * 12.3e3 * t).sin())
            .collect();
        let s = amplitude_spectrum(&t, &v, 0.0, &SpectrumOptions::default()).unwrap();
        let p = s.peaks(1, 0.0)[0];
        assert!((p.frequency - 12.3e3).abs() < 0.1 * s.bin_width(), "{p:?}");
        assert!((p.amplitude - 0.8).abs() < 0.02 * 0.8, "{p:?}");
    }

    #[test]
    fn window_kernels() {
        assert_eq!(Window::Hann.kernel(0.0), 1.0);
        assert!((Window::Hann.kernel(0.5) - 8.0 / (3.0 * PI)).abs() < 1e-12);
        assert!((Window::Rectangular.kernel(0.5) - 2.0 / PI).abs() < 1e-12);
    }

    #[test]
    fn damped_sine_has_one_dominant_peak() {
        let t: Vec<f64> = (0..4000).map(|i| i as f64 * DT).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|&t| 2.0 * (-t / 5e-4).exp() * (2.0 * PI * 7e3 * t).sin())
            .collect();
        let s = amplitude_spectrum(&t, &v, 0.0, &SpectrumOptions::default()).unwrap();
        let peaks = s.peaks(5, 1000.0);
        let top = peaks[0];
        assert!((top.frequency - 7e3).abs() < s.bin_width(), "{top:?}");
        for p in &peaks[1..] {
            assert!(
                p.bin_amplitude < 0.05 * top.bin_amplitude,
                "{p:?} vs {top:?}"
            );
        }
    }

    #[test]
    fn mean_removal() {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * DT).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|&t| 3.0 + (2.0 * PI * 10e3 * t).sin())
            .collect();
        let with = amplitude_spectrum(&t, &v, 0.0, &SpectrumOptions::default()).unwrap();
        assert!(with.amplitudes[0] < 1e-3, "{}", with.amplitudes[0]);
        let without = SpectrumOptions {
            remove_mean: false,
            ..Default::default()
        };
        let s = amplitude_spectrum(&t, &v, 0.0, &without).unwrap();
        assert!((s.amplitudes[0] - 3.0).abs() < 1e-3, "{}", s.amplitudes[0]);
        // The tone (bin 10, 1 kHz bins) is unaffected either way.
        assert!((with.amplitudes[10] - 1.0).abs() < 1e-6);
        assert!((s.amplitudes[10] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn onset_discards_earlier_samples() {
        // Garbage before 1 ms; 2048 samples of a 25 kHz tone from the onset on.
        let t: Vec<f64> = (0..3048).map(|i| i as f64 * DT).collect();
        let onset = 1000.0 * DT;
        let v: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t < onset - 0.5 * DT {
                    1e3 * (t * 1e7).sin()
                } else {
                    (2.0 * PI * 25e3 * (t - onset)).cos()
                }
            })
            .collect();
        let s = amplitude_spectrum(&t, &v, onset - 1e-12, &SpectrumOptions::default()).unwrap();
        assert_eq!(s.samples, 2048);
        let p = s.peaks(1, 0.0)[0];
        assert!((p.frequency - 25e3).abs() < s.bin_width());
        assert!((p.amplitude - 1.0).abs() < 0.02);
        assert!(s.amplitudes.iter().all(|&a| a < 1.05));
    }

    #[test]
    fn non_uniform_sampling_is_resampled() {
        // Jittered times (±30 % of Δt); the signal is evaluated at the true times.
        let n = 5000;
        let t: Vec<f64> = (0..n)
            .map(|i| {
                let jitter = if i == 0 || i == n - 1 {
                    0.0
                } else {
                    0.3 * (i as f64 * 1.7).sin()
                };
                (i as f64 + jitter) * DT
            })
            .collect();
        let v: Vec<f64> = t
            .iter()
            .map(|&t| (2.0 * PI * 2e3 * t).sin() + 0.5 * (2.0 * PI * 12e3 * t).sin())
            .collect();
        let s = amplitude_spectrum(&t, &v, 0.0, &SpectrumOptions::default()).unwrap();
        assert!(s.resampled);
        assert_eq!(s.samples, n);
        assert!((s.sample_interval - DT).abs() < 1e-15);
        let peaks = s.peaks(2, 1000.0);
        for (p, (f, a)) in peaks.iter().zip([(2e3, 1.0), (12e3, 0.5)]) {
            assert!((p.frequency - f).abs() < 0.1 * s.bin_width(), "{p:?}");
            assert!((p.amplitude - a).abs() < 0.02 * a, "{p:?}");
        }
        // Tiny round-off jitter (≤ 2e-8 Δt) does not trigger resampling.
        let t2: Vec<f64> = (0..n)
            .map(|i| (i as f64 + 1e-8 * (i as f64).sin()) * DT)
            .collect();
        let s2 = amplitude_spectrum(&t2, &v, 0.0, &SpectrumOptions::default()).unwrap();
        assert!(!s2.resampled);
    }

    #[test]
    fn resample_linear_is_exact_for_lines() {
        let ts = [0.0, 0.3, 1.1, 2.0, 2.2, 4.0];
        let vs: Vec<f64> = ts.iter().map(|t| 2.0 * t - 1.0).collect();
        let r = resample_linear(&ts, &vs, 0.8);
        for (i, v) in r.iter().enumerate() {
            assert!((v - (2.0 * 0.8 * i as f64 - 1.0)).abs() < 1e-12, "{i}: {v}");
        }
    }

    #[test]
    fn errors() {
        let t: Vec<f64> = (0..20).map(|i| i as f64).collect();
        let v = vec![1.0; 20];
        let o = SpectrumOptions::default();
        let msg = |r: Result<Spectrum, SpectrumError>| r.unwrap_err().to_string();
        assert!(msg(amplitude_spectrum(&t, &v[..19], 0.0, &o)).contains("20 times but 19"));
        assert!(msg(amplitude_spectrum(&t, &v, 12.5, &o)).contains("only 7 samples"));
        assert_eq!(
            amplitude_spectrum(&t, &v, 12.5, &o).unwrap_err(),
            SpectrumError::TooFewSamples { found: 7 }
        );
        let mut vn = v.clone();
        vn[3] = f64::NAN;
        assert!(msg(amplitude_spectrum(&t, &vn, 0.0, &o)).contains("non-finite value at index 3"));
        let mut tn = t.clone();
        tn[4] = f64::INFINITY;
        assert!(msg(amplitude_spectrum(&tn, &v, 0.0, &o)).contains("non-finite time at index 4"));
        let mut td = t.clone();
        td[5] = td[4];
        assert!(msg(amplitude_spectrum(&td, &v, 0.0, &o)).contains("times[5] <= times[4]"));
        assert!(msg(amplitude_spectrum(&t, &v, f64::NAN, &o)).contains("onset"));
        // Exactly 8 samples is accepted.
        let s = amplitude_spectrum(&t, &v, 12.0, &o).unwrap();
        assert_eq!(s.samples, 8);
    }

    #[test]
    fn csv_output() {
        let (t, v) = three_tones();
        let s = amplitude_spectrum(&t[..64], &v[..64], 0.0, &SpectrumOptions::default()).unwrap();
        let mut out = Vec::new();
        write_spectrum_csv(&s, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("frequency,amplitude"));
        let rows: Vec<(f64, f64)> = lines
            .map(|l| {
                let (f, a) = l.split_once(',').unwrap();
                (f.parse().unwrap(), a.parse().unwrap())
            })
            .collect();
        assert_eq!(rows.len(), s.frequencies.len());
        for ((f, a), (fe, ae)) in rows.iter().zip(s.frequencies.iter().zip(&s.amplitudes)) {
            assert_eq!(f, fe);
            assert_eq!(a, ae);
        }
    }

    #[test]
    fn detrending_removes_a_ramp_under_a_tone() {
        // A 12 kHz tone of amplitude 0.5 on a ramp rising by 10 over 5 ms:
        // without detrending the ramp's leakage dominates the low bins.
        let n = 5000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-6).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|&t| 2000.0 * t + 0.5 * (2.0 * std::f64::consts::PI * 12e3 * t).sin())
            .collect();
        let opts = SpectrumOptions {
            detrend: true,
            ..Default::default()
        };
        let s = amplitude_spectrum(&t, &v, 0.0, &opts).unwrap();
        let p = s.peaks(1, 1000.0);
        assert!(
            (p[0].frequency - 12e3).abs() < 0.1 * s.bin_width(),
            "{:?}",
            p[0]
        );
        assert!((p[0].amplitude - 0.5).abs() < 0.01, "{:?}", p[0]);
        let plain = amplitude_spectrum(&t, &v, 0.0, &SpectrumOptions::default()).unwrap();
        assert!(
            plain.peaks(1, 1000.0)[0].frequency < 1e3,
            "the ramp dominates without detrending"
        );
    }
}
