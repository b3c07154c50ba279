//! Continual-learning metrics over an accuracy matrix, and summaries across seeds.
//!
//! `R[i][j]` = test accuracy on task `j` after training task `i` (0-based here; T tasks), plus the
//! untrained row `b_j`. Definitions (see `neutouch-format.md`, "Metric definitions in use"):
//! - ACC = `(1/T) Σ_j R[T-1][j]`, the unweighted mean over tasks (GEM). Avalanche's sample-weighted
//!   stream accuracy is [`AccuracyMatrix::acc_sample_weighted`].
//! - BWT, paper form (Eq. 9; GEM's released code): `(1/T) Σ_{j<T-1} (R[T-1][j] − R[j][j])` — the
//!   last task's term is 0 but it still counts in the divisor.
//! - BWT, GEM-paper/Avalanche/Mammoth form: the same sum divided by T − 1. For T = 3 the paper's
//!   value is 2/3 of this one.
//! - FWT = `(1/(T−1)) Σ_{j≥1} (R[j−1][j] − b_j)` (≈ 0 by construction with one head per task).
//! - Forgetting, Avalanche: mean over j < T−1 of `R[j][j] − R[T-1][j]`.
//! - Forgetting, Chaudhry et al. (2018)/Mammoth: mean over j < T−1 of
//!   `max_{i<T−1} R[i][j] − R[T-1][j]`
//!   (the maximum runs over every row before the last, as in those definitions).

use serde::{Deserialize, Serialize};

/// Accuracies of one run of the protocol.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AccuracyMatrix {
    /// Task names in training order.
    pub tasks: Vec<String>,
    /// Test-set sizes (for the sample-weighted accuracy).
    pub n_test: Vec<usize>,
    /// `b_j`: accuracy of the untrained model on each task.
    pub untrained: Vec<f64>,
    /// `rows[i]` = accuracies on every task after training task `i`; `None` for rows a joint
    /// (multi-task) learner never produces (it only has the final row).
    pub rows: Vec<Option<Vec<f64>>>,
}

impl AccuracyMatrix {
    /// Number of tasks T.
    pub fn n_tasks(&self) -> usize {
        self.tasks.len()
    }

    /// `R[i][j]`, if row `i` was measured.
    pub fn r(&self, i: usize, j: usize) -> Option<f64> {
        self.rows.get(i)?.as_ref()?.get(j).copied()
    }

    /// The final row (after the last task, or after joint training).
    pub fn final_row(&self) -> Option<&[f64]> {
        self.rows.last()?.as_deref()
    }

    /// Whether every row was measured (a sequential run); BWT/FWT/forgetting need it.
    pub fn is_sequential(&self) -> bool {
        self.rows.iter().all(Option::is_some)
    }

    /// ACC: unweighted mean of the final row.
    pub fn acc(&self) -> Option<f64> {
        let row = self.final_row()?;
        (!row.is_empty()).then(|| row.iter().sum::<f64>() / row.len() as f64)
    }

    /// Avalanche-style stream accuracy: final row weighted by test-set size.
    pub fn acc_sample_weighted(&self) -> Option<f64> {
        let row = self.final_row()?;
        let n: usize = self.n_test.iter().sum();
        (n > 0).then(|| {
            row.iter()
                .zip(&self.n_test)
                .map(|(a, &k)| a * k as f64)
                .sum::<f64>()
                / n as f64
        })
    }

    fn bwt_sum(&self) -> Option<f64> {
        let t = self.n_tasks();
        if !self.is_sequential() || t < 2 {
            return None;
        }
        (0..t - 1)
            .map(|j| Some(self.r(t - 1, j)? - self.r(j, j)?))
            .sum()
    }

    /// BWT as in the paper's Eq. 9 (divides by T).
    pub fn bwt_paper(&self) -> Option<f64> {
        Some(self.bwt_sum()? / self.n_tasks() as f64)
    }

    /// BWT as in GEM's paper, Avalanche and Mammoth (divides by T − 1).
    pub fn bwt_gem(&self) -> Option<f64> {
        Some(self.bwt_sum()? / (self.n_tasks() - 1) as f64)
    }

    /// FWT = `(1/(T−1)) Σ_{j≥1} (R[j−1][j] − b_j)`.
    pub fn fwt(&self) -> Option<f64> {
        let t = self.n_tasks();
        if !self.is_sequential() || t < 2 {
            return None;
        }
        let s: Option<f64> = (1..t)
            .map(|j| Some(self.r(j - 1, j)? - self.untrained.get(j)?))
            .sum();
        Some(s? / (t - 1) as f64)
    }

    /// Per-task forgetting `R[j][j] − R[T-1][j]` (Avalanche), for j < T − 1.
    pub fn forgetting_per_task_avalanche(&self) -> Option<Vec<f64>> {
        let t = self.n_tasks();
        if !self.is_sequential() || t < 2 {
            return None;
        }
        (0..t - 1)
            .map(|j| Some(self.r(j, j)? - self.r(t - 1, j)?))
            .collect()
    }

    /// Per-task forgetting `max_{i<T−1} R[i][j] − R[T-1][j]` (Chaudhry et al.), for j < T − 1.
    pub fn forgetting_per_task_chaudhry(&self) -> Option<Vec<f64>> {
        let t = self.n_tasks();
        if !self.is_sequential() || t < 2 {
            return None;
        }
        (0..t - 1)
            .map(|j| {
                let best = (0..t - 1)
                    .map(|i| self.r(i, j))
                    .collect::<Option<Vec<f64>>>()?;
                let best = best.into_iter().fold(f64::MIN, f64::max);
                Some(best - self.r(t - 1, j)?)
            })
            .collect()
    }

    /// Mean Avalanche forgetting over the first T − 1 tasks.
    pub fn forgetting_avalanche(&self) -> Option<f64> {
        mean(&self.forgetting_per_task_avalanche()?)
    }

    /// Mean Chaudhry forgetting over the first T − 1 tasks.
    pub fn forgetting_chaudhry(&self) -> Option<f64> {
        mean(&self.forgetting_per_task_chaudhry()?)
    }

    /// All scalar metrics, labelled (for JSON output).
    pub fn scores(&self) -> Scores {
        Scores {
            acc: self.acc(),
            acc_sample_weighted: self.acc_sample_weighted(),
            bwt_paper_div_t: self.bwt_paper(),
            bwt_gem_div_t_minus_1: self.bwt_gem(),
            fwt: self.fwt(),
            forgetting_avalanche: self.forgetting_avalanche(),
            forgetting_chaudhry: self.forgetting_chaudhry(),
        }
    }
}

/// The scalar metrics of one accuracy matrix; `None` where undefined (e.g. BWT of a joint run).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scores {
    pub acc: Option<f64>,
    pub acc_sample_weighted: Option<f64>,
    pub bwt_paper_div_t: Option<f64>,
    pub bwt_gem_div_t_minus_1: Option<f64>,
    pub fwt: Option<f64>,
    pub forgetting_avalanche: Option<f64>,
    pub forgetting_chaudhry: Option<f64>,
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Mean and spread of a metric across seeds. With `n == 1` the SEM and the interval are NaN
/// (serialised as `null`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub mean: f64,
    /// Standard error of the mean (sample standard deviation / √n).
    pub sem: f64,
    /// Two-sided 95 % confidence interval from Student's t with n − 1 degrees of freedom.
    pub ci95_low: f64,
    pub ci95_high: f64,
    pub n: usize,
}

impl Summary {
    /// Summarise values (non-finite values are an error of the caller: they propagate). `None` if empty.
    pub fn of(values: &[f64]) -> Option<Summary> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let m = values.iter().sum::<f64>() / n as f64;
        if n == 1 {
            return Some(Summary {
                mean: m,
                sem: f64::NAN,
                ci95_low: f64::NAN,
                ci95_high: f64::NAN,
                n,
            });
        }
        let var = values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64;
        let sem = (var / n as f64).sqrt();
        let h = t_quantile_975(n - 1) * sem;
        Some(Summary {
            mean: m,
            sem,
            ci95_low: m - h,
            ci95_high: m + h,
            n,
        })
    }
}

/// 0.975 quantile of Student's t with `df` degrees of freedom (exact table to 30, then the
/// Cornish–Fisher expansion, accurate to ~1e-5 there).
pub fn t_quantile_975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706205, 4.302653, 3.182446, 2.776445, 2.570582, 2.446912, 2.364624, 2.306004, 2.262157,
        2.228139, 2.200985, 2.178813, 2.160369, 2.144787, 2.131450, 2.119905, 2.109816, 2.100922,
        2.093024, 2.085963, 2.079614, 2.073873, 2.068658, 2.063899, 2.059539, 2.055529, 2.051831,
        2.048407, 2.045230, 2.042272,
    ];
    if df == 0 {
        return f64::NAN;
    }
    if df <= 30 {
        return TABLE[df - 1];
    }
    let z = 1.959963984540054f64;
    let v = df as f64;
    z + (z.powi(3) + z) / (4.0 * v)
        + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * v * v)
        + (3.0 * z.powi(7) + 19.0 * z.powi(5) + 17.0 * z.powi(3) - 15.0 * z) / (384.0 * v * v * v)
}

#[cfg(test)]
mod tests;
