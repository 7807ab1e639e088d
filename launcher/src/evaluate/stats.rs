//! The statistics of the tables: means with population standard deviations, and the
//! bootstrap confidence interval of a mean over seeds.

use yana_shared::rng::Rng;

/// Resamples of [`bootstrap_ci`].
const BOOTSTRAP_RESAMPLES: usize = 10_000;

/// The 95 % percentile bootstrap confidence interval of the mean of `values`: the 2.5th and
/// 97.5th percentiles of the means of [`BOOTSTRAP_RESAMPLES`] resamples with replacement,
/// drawn from a fixed seed (the same values give the same interval).
pub fn bootstrap_ci(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = Rng::new(0x5eed_c1);
    let n = values.len();
    let mut means: Vec<f64> = (0..BOOTSTRAP_RESAMPLES).map(|_| (0..n).map(|_| values[rng.below(n)]).sum::<f64>() / n as f64).collect();
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((BOOTSTRAP_RESAMPLES - 1) as f64 * q).round() as usize];
    (at(0.025), at(0.975))
}


pub(crate) fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt())
}
