//! Every statistic of yana's tables, in one place:
//!
//! - [`mean_std`]: the mean and population standard deviation over an experiment's repeats
//!   (`eval.csv`'s means and deviations, as the paper's tables give them);
//! - [`bootstrap_ci`]: the 95 % percentile interval of a mean over seeds, 10,000 resamples
//!   (`eval.csv`'s `*_ci_lo`/`*_ci_hi`, the sums' intervals in `eval.md`);
//! - [`bootstrap_se`]: standard errors (sample deviation, n − 1) of scores over episodes,
//!   2,000 resamples shared by every model so that differences are paired (`launcher
//!   validate`, `selection.csv`);
//! - [`sum_of_means_ci`], [`mean_of_rates_ci`]: normal-approximation 95 % intervals over
//!   episodes of a sum of experiments' means and of a mean of their rates (`launcher check`).
//!
//! Each draws from a fixed seed of its own, so the same inputs give the same numbers.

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

/// The mean of `v` and its population standard deviation.
pub(crate) fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt())
}

/// The 95 % normal-approximation interval over episodes of a sum of means: `parts` holds
/// each experiment's mean, population standard deviation and episode count; the sum's
/// standard error is the root of the summed squared standard errors (sample deviation,
/// n − 1; experiments independent). Where few or no collisions were seen that has little or
/// no width, so the half-width is at least the rule of three's: no event in N episodes bounds
/// a per-episode rate by 3 / N, and the sum of k such means by 3 k / N. Clamped at 0.
pub fn sum_of_means_ci(parts: &[(f64, f64, usize)]) -> (f64, f64) {
    let sum: f64 = parts.iter().map(|p| p.0).sum();
    let var: f64 = parts.iter().map(|&(_, sd, n)| sd * sd / (n.max(2) - 1) as f64).sum();
    let episodes: usize = parts.iter().map(|p| p.2).sum();
    let half = (1.96 * var.sqrt()).max(3.0 * parts.len() as f64 / episodes.max(1) as f64);
    ((sum - half).max(0.0), sum + half)
}

/// The 95 % normal-approximation interval of a mean of rates: `parts` holds each
/// experiment's rate and the number of trials it is over (robots of all its episodes); each
/// rate's variance is the binomial p (1 − p) / n, and the half-width at least the rule of
/// three's, 3 / (all trials), for a rate seen at 0 or 1. Clamped to [0, 1].
pub fn mean_of_rates_ci(parts: &[(f64, usize)]) -> (f64, f64) {
    let k = parts.len().max(1) as f64;
    let mean = parts.iter().map(|p| p.0).sum::<f64>() / k;
    let var = parts.iter().map(|&(p, n)| p * (1.0 - p) / n.max(1) as f64).sum::<f64>() / (k * k);
    let trials: usize = parts.iter().map(|p| p.1).sum();
    let half = (1.96 * var.sqrt()).max(3.0 / trials.max(1) as f64);
    ((mean - half).max(0.0), (mean + half).min(1.0))
}

/// Resamples of [`bootstrap_se`].
const BOOTSTRAP: usize = 2000;

/// Bootstrap standard errors over episodes (the same resamples for every model, so that
/// differences are paired): of each model's score, and of `a`'s score minus `b`'s for each
/// `(a, b)` of `pairs`. `tallies[m][e]` is model `m`'s episode `e`: its robots, and its goals
/// minus collisions; a score is the ratio of their sums.
pub(crate) fn bootstrap_se(tallies: &[Vec<(f64, f64)>], pairs: &[(usize, usize)]) -> (Vec<f64>, Vec<f64>) {
    let n = tallies.first().map_or(0, Vec::len);
    if n == 0 {
        return (vec![0.0; tallies.len()], vec![0.0; pairs.len()]);
    }
    let mut rng = Rng::new(0x5e1ec7);
    let mut scores = vec![Vec::with_capacity(BOOTSTRAP); tallies.len()];
    let mut diffs = vec![Vec::with_capacity(BOOTSTRAP); pairs.len()];
    let mut picks = vec![0usize; n];
    for _ in 0..BOOTSTRAP {
        picks.iter_mut().for_each(|p| *p = rng.below(n));
        let s: Vec<f64> = tallies
            .iter()
            .map(|t| {
                let (robots, net) = picks.iter().fold((0.0, 0.0), |(r, g), &i| (r + t[i].0, g + t[i].1));
                net / robots.max(1.0)
            })
            .collect();
        for (d, &(a, b)) in diffs.iter_mut().zip(pairs) {
            d.push(s[a] - s[b]);
        }
        for (acc, v) in scores.iter_mut().zip(s) {
            acc.push(v);
        }
    }
    let sd = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    };
    (scores.iter().map(|v| sd(v)).collect(), diffs.iter().map(|d| sd(d)).collect())
}
