//! The running sums behind an [`Accuracy`]: what [`super::evaluate_track`]
//! needs of each scored epoch, taken as the epochs come.
//!
//! Why: the accuracy used to be computed from the list of per-epoch errors
//! and the lists of velocity, yaw and side-slip differences, held whole; a
//! caller that wants the summary alone (`fuse` scoring a long log) need not
//! hold them. Every sum is taken in epoch order from the same start as the
//! standard library's `f64` sum, so the numbers are the same bits as the
//! lists gave.
use super::{cep_eq237, percentile_sorted, Accuracy, CepOptions, EpochError};

/// What `f64`'s `Sum` starts from (the sum of no values).
fn sum_start() -> f64 {
    std::iter::empty::<f64>().sum()
}

/// A sum of squares and its count: an RMS in the making.
#[derive(Debug, Clone, Copy)]
struct SquareSum {
    sum: f64,
    n: usize,
}

impl SquareSum {
    fn new() -> Self {
        SquareSum {
            sum: sum_start(),
            n: 0,
        }
    }
    fn push(&mut self, x: f64) {
        self.sum += x * x;
        self.n += 1;
    }
    /// The RMS, None without values.
    fn rms(self) -> Option<f64> {
        (self.n > 0).then(|| (self.sum / self.n as f64).sqrt())
    }
}

/// The scored epochs so far, as sums (and the horizontal errors, which the
/// percentiles need all of).
#[derive(Debug, Clone)]
pub(super) struct Tally {
    n: usize,
    ex: f64,
    ey: f64,
    ex2: f64,
    ey2: f64,
    along2: f64,
    cross2: f64,
    h: Vec<f64>,
    nees: f64,
    nees_n: usize,
    /// vx, vy, yaw rate, yaw and side-slip differences.
    sums: [SquareSum; 5],
}

impl Tally {
    /// No epoch yet, room for `epochs` of them (reserved, not touched).
    pub(super) fn new(epochs: usize) -> Self {
        let z = sum_start();
        Tally {
            n: 0,
            ex: z,
            ey: z,
            ex2: z,
            ey2: z,
            along2: z,
            cross2: z,
            h: Vec::with_capacity(epochs),
            nees: z,
            nees_n: 0,
            sums: [SquareSum::new(); 5],
        }
    }

    /// Whether no epoch was scored.
    pub(super) fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// One scored epoch: its error and its differences of vx, vy, yaw
    /// rate, yaw and side-slip (`d`, None where a side lacks the value).
    pub(super) fn push(&mut self, e: &EpochError, d: [Option<f64>; 5]) {
        self.n += 1;
        self.ex += e.ex;
        self.ey += e.ey;
        self.ex2 += e.ex.powi(2);
        self.ey2 += e.ey.powi(2);
        self.along2 += e.along.powi(2);
        self.cross2 += e.cross.powi(2);
        self.h.push(e.h);
        if let Some(v) = e.nees {
            self.nees += v;
            self.nees_n += 1;
        }
        for (s, d) in self.sums.iter_mut().zip(d) {
            if let Some(d) = d {
                s.push(d);
            }
        }
    }

    /// The accuracy of the epochs pushed (at least one), time offset `delta`.
    pub(super) fn accuracy(mut self, opts: &CepOptions, delta: f64) -> Accuracy {
        let n = self.n;
        let nf = n as f64;
        let sigma_x = (self.ex2 / nf).sqrt();
        let sigma_y = (self.ey2 / nf).sqrt();
        let drms = (sigma_x * sigma_x + sigma_y * sigma_y).sqrt();
        self.h.sort_by(f64::total_cmp);
        let h = &self.h;
        let [vx, vy, yr, yaw, beta] = self.sums;
        Accuracy {
            n,
            cep_m: cep_eq237(sigma_x, sigma_y),
            cep50_m: percentile_sorted(h, 0.50),
            cep95_m: percentile_sorted(h, 0.95),
            rms_m: drms,
            drms2_m: 2.0 * drms,
            max_m: h[n - 1],
            sigma_x_m: sigma_x,
            sigma_y_m: sigma_y,
            mean_x_m: self.ex / nf,
            mean_y_m: self.ey / nf,
            along_rms_m: (self.along2 / nf).sqrt(),
            cross_rms_m: (self.cross2 / nf).sqrt(),
            nees_mean: (self.nees_n > 0).then(|| self.nees / self.nees_n as f64),
            time_offset_s: delta,
            rms_vx: opts.vx.then(|| vx.rms()),
            rms_vy: opts.vy.then(|| vy.rms()),
            rms_yaw_rate: opts.yaw_rate.then(|| yr.rms()),
            rms_yaw_deg: opts.yaw.then(|| yaw.rms()),
            rms_beta_deg: opts.beta.then(|| beta.rms()),
        }
    }
}
