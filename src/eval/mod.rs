//! Accuracy of a fused attitude against the truth: the numbers `glass-ahrs eval` prints.
//!
//! Computation over time series; [`evaluate`] is the entry point, [`load`] reads a fused
//! recording for it, and [`fuse_simulation`] runs a simulation through a filter in memory
//! (tests, benchmarks).

use crate::convert::sim_gps_fix;
use glass_core::attitude::{Euler, wrap_deg};
use glass_core::{Ahrs, Config, GainError, Mode};
use glass_format::{Decoded, Message, Messages, RecordError};
use glass_sim::{SimError, SimEvent, SimOptions, Simulator};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a recording or a simulation could not be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The recording could not be read.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// It holds no fused attitude.
    #[error("{0}: no /ahrs/attitude messages; run `glass-ahrs fuse` on it first")]
    NoAttitude(PathBuf),
    /// It holds no truth.
    #[error("{0}: no /truth/attitude messages to compare with")]
    NoTruth(PathBuf),
    /// The simulation's options do not fit together.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The filter's noise model admits no gain.
    #[error("the gyro error model admits no gain: {0}")]
    Gain(#[from] GainError),
}

/// One fused output sample, degrees (as in `/ahrs/attitude`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FusedSample {
    /// Sample time, ns.
    pub t_ns: u64,
    /// `[yaw, pitch, roll]`, °.
    pub attitude_deg: [f64; 3],
    /// Estimated bias `[p, q, r]`, °/s.
    pub bias_dps: [f64; 3],
    /// Mode.
    pub mode: Mode,
    /// Filter 1σ `[yaw, pitch, roll]`, °.
    pub sigma_deg: [f64; 3],
}

/// One truth sample, degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthSample {
    /// Sample time, ns.
    pub t_ns: u64,
    /// `[yaw, pitch, roll]`, °.
    pub attitude_deg: [f64; 3],
    /// True bias `[p, q, r]`, °/s, when known.
    pub bias_dps: Option<[f64; 3]>,
}

/// Per-axis numbers, `[yaw, pitch, roll]` in JSON as named fields.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Axes {
    /// Yaw.
    pub yaw: f64,
    /// Pitch.
    pub pitch: f64,
    /// Roll.
    pub roll: f64,
}

impl From<[f64; 3]> for Axes {
    fn from(v: [f64; 3]) -> Self {
        Self {
            yaw: v[0],
            pitch: v[1],
            roll: v[2],
        }
    }
}

impl Axes {
    /// The largest of the three.
    #[must_use]
    pub fn max(&self) -> f64 {
        self.yaw.max(self.pitch).max(self.roll)
    }
}

/// Error statistics over a set of samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Samples counted.
    pub samples: usize,
    /// Root-mean-square error per axis, °.
    pub rms_deg: Axes,
    /// Largest absolute error per axis, °.
    pub max_deg: Axes,
    /// Root-mean-square of the total rotation error, ° (defined at every attitude).
    pub rotation_rms_deg: f64,
    /// Largest total rotation error, °.
    pub rotation_max_deg: f64,
}

/// What happened in one GPS outage (a gap between valid fixes longer than 2 s).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OutageReport {
    /// Time of the last valid fix before the gap, s from the recording's first sample.
    pub start_s: f64,
    /// Length of the gap, s.
    pub duration_s: f64,
    /// Absolute error `[yaw, pitch, roll]` this many seconds into the outage, °.
    pub error_deg_at: BTreeMap<String, Axes>,
    /// The filter's reported 1σ at the same times, °.
    pub sigma_deg_at: BTreeMap<String, Axes>,
    /// Largest error during the outage, °.
    pub max_error_deg: Axes,
}

/// The whole evaluation, as `eval --json` prints it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// Fused samples read.
    pub fused_samples: usize,
    /// Truth samples read.
    pub truth_samples: usize,
    /// Truth samples matched with a fused sample.
    pub matched_samples: usize,
    /// First time the mode left `aligning`, s (`null` if never).
    pub aligned_at_s: Option<f64>,
    /// Errors over `aided` samples after alignment, |pitch| ≤ 80°.
    pub aided: ErrorStats,
    /// Errors over `coasting` samples.
    pub coasting: ErrorStats,
    /// Errors over every sample after alignment.
    pub after_alignment: ErrorStats,
    /// Errors over every sample from the first GPS fix on (the filter's 1σ is finite), any
    /// mode: for records too short to align.
    pub after_first_fix: ErrorStats,
    /// Bias error tolerance used for convergence, °/s.
    pub bias_tolerance_dps: f64,
    /// First time after which every bias error stays within tolerance for 60 s, s.
    pub bias_convergence_s: Option<f64>,
    /// Root-mean-square bias error after convergence, °/s, per gyro axis `p, q, r`.
    pub bias_rms_dps_after_convergence: Option<[f64; 3]>,
    /// GPS outages found in the data.
    pub outages: Vec<OutageReport>,
    /// Fraction of samples from the first fix on whose error is within the reported 1σ.
    pub within_1sigma: Axes,
    /// Fraction within 2σ.
    pub within_2sigma: Axes,
    /// Fused samples in each mode.
    pub modes: BTreeMap<String, usize>,
}

/// Samples steeper than this are left out of the per-axis Euler errors (yaw and roll are
/// not defined at the vertical); the rotation error still counts them.
pub const MAX_EULER_PITCH_DEG: f64 = 80.0;

/// Default bias tolerance for "converged": 0.01 °/s (36 °/h), a drift of 0.6 °/min.
pub const DEFAULT_BIAS_TOLERANCE_DPS: f64 = 0.01;

#[derive(Default)]
struct Accumulator {
    n: usize,
    sum_sq: [f64; 3],
    max: [f64; 3],
    n_rot: usize,
    rot_sq: f64,
    rot_max: f64,
}

impl Accumulator {
    fn add(&mut self, err: Option<[f64; 3]>, rotation_deg: f64) {
        if let Some(e) = err {
            self.n += 1;
            for ((sq, max), e) in self.sum_sq.iter_mut().zip(&mut self.max).zip(e) {
                *sq += e * e;
                *max = max.max(e.abs());
            }
        }
        self.n_rot += 1;
        self.rot_sq += rotation_deg * rotation_deg;
        self.rot_max = self.rot_max.max(rotation_deg);
    }

    fn stats(&self) -> ErrorStats {
        let n = self.n.max(1) as f64;
        ErrorStats {
            samples: self.n,
            rms_deg: self.sum_sq.map(|s| (s / n).sqrt()).into(),
            max_deg: self.max.into(),
            rotation_rms_deg: (self.rot_sq / self.n_rot.max(1) as f64).sqrt(),
            rotation_max_deg: self.rot_max,
        }
    }
}

/// Error `[yaw, pitch, roll]` of `fused` against `truth`, yaw and roll wrapped, °.
#[must_use]
pub fn euler_error_deg(fused: &[f64; 3], truth: &[f64; 3]) -> [f64; 3] {
    [
        wrap_deg(fused[0] - truth[0]),
        fused[1] - truth[1],
        wrap_deg(fused[2] - truth[2]),
    ]
}

/// Total rotation between two attitudes given in degrees, °.
#[must_use]
pub fn rotation_error_deg(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let qa = Euler::from_degrees(a[0], a[1], a[2]).to_quaternion();
    let qb = Euler::from_degrees(b[0], b[1], b[2]).to_quaternion();
    qa.angle_to(&qb).to_degrees()
}

/// Compares `fused` (time-ordered) with `truth`; `gps_valid_times_ns` are the times of the
/// valid GPS fixes (for finding outages).
#[must_use]
pub fn evaluate(
    fused: &[FusedSample],
    truth: &[TruthSample],
    gps_valid_times_ns: &[u64],
    bias_tolerance_dps: f64,
) -> Report {
    let t0 = fused
        .first()
        .map_or(0, |f| f.t_ns)
        .min(truth.first().map_or(u64::MAX, |t| t.t_ns));
    let secs = |t: u64| (t as f64 - t0 as f64) * 1e-9;
    let mut modes = BTreeMap::new();
    for f in fused {
        *modes.entry(f.mode.as_str().to_string()).or_insert(0) += 1;
    }
    let aligned_at = fused
        .iter()
        .find(|f| f.mode != Mode::Aligning)
        .map(|f| f.t_ns);

    // Pair each truth sample with the newest fused sample at or before it (≤ 100 ms).
    let mut pairs: Vec<(&TruthSample, &FusedSample)> = Vec::with_capacity(truth.len());
    for t in truth {
        let idx = fused.partition_point(|f| f.t_ns <= t.t_ns);
        if let Some(f) = idx.checked_sub(1).map(|i| &fused[i])
            && t.t_ns - f.t_ns <= 100_000_000
        {
            pairs.push((t, f));
        }
    }

    let mut aided = Accumulator::default();
    let mut coasting = Accumulator::default();
    let mut after = Accumulator::default();
    let mut initialized = Accumulator::default();
    let mut in1 = [0usize; 3];
    let mut in2 = [0usize; 3];
    let mut n_sigma = 0usize;
    for (t, f) in &pairs {
        // Before the first fix the filter knows nothing and says so (1σ of 180°).
        if f.sigma_deg[0] >= 180.0 {
            continue;
        }
        let rot = rotation_error_deg(&f.attitude_deg, &t.attitude_deg);
        let err = (t.attitude_deg[1].abs() <= MAX_EULER_PITCH_DEG)
            .then(|| euler_error_deg(&f.attitude_deg, &t.attitude_deg));
        initialized.add(err, rot);
        if aligned_at.is_some_and(|a| f.t_ns >= a) {
            after.add(err, rot);
            match f.mode {
                Mode::Aided => aided.add(err, rot),
                Mode::Coasting => coasting.add(err, rot),
                _ => {}
            }
        }
        if let Some(e) = err {
            n_sigma += 1;
            for (i, (e, s)) in e.iter().zip(&f.sigma_deg).enumerate() {
                in1[i] += usize::from(e.abs() <= *s);
                in2[i] += usize::from(e.abs() <= 2.0 * s);
            }
        }
    }
    let frac = |c: [usize; 3]| -> Axes { c.map(|x| x as f64 / n_sigma.max(1) as f64).into() };

    let (bias_convergence, bias_rms) = bias_convergence(&pairs, bias_tolerance_dps);

    let outages = find_outages(gps_valid_times_ns, &pairs, t0);

    Report {
        fused_samples: fused.len(),
        truth_samples: truth.len(),
        matched_samples: pairs.len(),
        aligned_at_s: aligned_at.map(secs),
        aided: aided.stats(),
        coasting: coasting.stats(),
        after_alignment: after.stats(),
        after_first_fix: initialized.stats(),
        bias_tolerance_dps,
        bias_convergence_s: bias_convergence.map(secs),
        bias_rms_dps_after_convergence: bias_rms,
        outages,
        within_1sigma: frac(in1),
        within_2sigma: frac(in2),
        modes,
    }
}

/// First time after which every bias error stays within `tol` for 60 s (or to the end of
/// the data), and the rms bias error from then on.
fn bias_convergence(
    pairs: &[(&TruthSample, &FusedSample)],
    tol: f64,
) -> (Option<u64>, Option<[f64; 3]>) {
    let errs: Vec<(u64, [f64; 3])> = pairs
        .iter()
        .filter_map(|(t, f)| {
            let b = t.bias_dps?;
            Some((t.t_ns, [0, 1, 2].map(|i| f.bias_dps[i] - b[i])))
        })
        .collect();
    let within = |e: &[f64; 3]| e.iter().all(|x| x.abs() <= tol);
    let mut start: Option<usize> = None;
    let mut found = None;
    for (i, (t, e)) in errs.iter().enumerate() {
        if within(e) {
            let s = *start.get_or_insert(i);
            if t - errs[s].0 >= 60_000_000_000 {
                found = Some(s);
                break;
            }
        } else {
            start = None;
        }
    }
    if found.is_none() {
        // Within tolerance up to the end of a record shorter than 60 s after convergence.
        found = start;
    }
    let Some(s) = found else {
        return (None, None);
    };
    let tail = &errs[s..];
    let n = tail.len().max(1) as f64;
    let rms = [0, 1, 2].map(|i| (tail.iter().map(|(_, e)| e[i] * e[i]).sum::<f64>() / n).sqrt());
    (Some(errs[s].0), Some(rms))
}

fn find_outages(
    gps_ns: &[u64],
    pairs: &[(&TruthSample, &FusedSample)],
    t0: u64,
) -> Vec<OutageReport> {
    let mut out = Vec::new();
    for w in gps_ns.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b.saturating_sub(a) <= 2_000_000_000 {
            continue;
        }
        let mut err_at = BTreeMap::new();
        let mut sig_at = BTreeMap::new();
        for into_secs in [60u64, 120, 300] {
            let t = a + into_secs * 1_000_000_000;
            if t >= b {
                continue;
            }
            let idx = pairs.partition_point(|(tr, _)| tr.t_ns < t);
            if let Some((tr, f)) = pairs.get(idx) {
                let e = euler_error_deg(&f.attitude_deg, &tr.attitude_deg).map(f64::abs);
                err_at.insert(into_secs.to_string(), e.into());
                sig_at.insert(into_secs.to_string(), f.sigma_deg.into());
            }
        }
        let mut max = [0.0f64; 3];
        for (tr, f) in pairs.iter().filter(|(tr, _)| tr.t_ns > a && tr.t_ns < b) {
            let e = euler_error_deg(&f.attitude_deg, &tr.attitude_deg);
            for i in 0..3 {
                max[i] = max[i].max(e[i].abs());
            }
        }
        out.push(OutageReport {
            start_s: (a - t0) as f64 * 1e-9,
            duration_s: (b - a) as f64 * 1e-9,
            error_deg_at: err_at,
            sigma_deg_at: sig_at,
            max_error_deg: max.into(),
        });
    }
    out
}

/// A fused sample from a filter estimate.
#[must_use]
pub fn fused_sample(t_ns: u64, est: &glass_core::Estimate) -> FusedSample {
    FusedSample {
        t_ns,
        attitude_deg: est.attitude.to_degrees_normalized(),
        bias_dps: est.bias_rad_per_sec.map(f64::to_degrees),
        mode: est.mode,
        sigma_deg: est.sigma_rad.map(f64::to_degrees),
    }
}

/// Everything a simulation run through a filter produced, in memory.
#[derive(Clone, Debug, Default)]
pub struct FusedRun {
    /// One per gyro sample.
    pub fused: Vec<FusedSample>,
    /// Truth samples.
    pub truth: Vec<TruthSample>,
    /// Times of valid GPS fixes.
    pub gps_valid_ns: Vec<u64>,
    /// The filter's counters at the end.
    pub counters: glass_core::Counters,
    /// The filter's estimate at the end.
    pub last: Option<glass_core::Estimate>,
}

impl FusedRun {
    /// [`evaluate`] with the default bias tolerance.
    #[must_use]
    pub fn report(&self) -> Report {
        evaluate(
            &self.fused,
            &self.truth,
            &self.gps_valid_ns,
            DEFAULT_BIAS_TOLERANCE_DPS,
        )
    }
}

/// Simulates `opts` and fuses it with a filter made from `cfg`, in memory.
///
/// # Errors
/// [`EvalError`] when the options or the filter's noise model are unusable.
pub fn fuse_simulation(opts: &SimOptions, cfg: Config) -> Result<FusedRun, EvalError> {
    let sim = Simulator::new(*opts)?;
    let mut filter = Ahrs::new(cfg)?;
    let mut run = FusedRun::default();
    sim.run(|t_ns, ev| match ev {
        SimEvent::Gyro(rate) => {
            filter.propagate(t_ns, &rate);
            run.fused.push(fused_sample(t_ns, &filter.estimate()));
        }
        SimEvent::Gps(epoch) => {
            if epoch.valid {
                run.gps_valid_ns.push(t_ns);
            }
            // A rejected fix is counted by the filter itself.
            let _ = filter.correct(t_ns, &sim_gps_fix(&epoch));
        }
        SimEvent::Truth {
            attitude,
            bias_rad_per_sec,
        } => run.truth.push(TruthSample {
            t_ns,
            attitude_deg: attitude.to_degrees_normalized(),
            bias_dps: Some(bias_rad_per_sec.map(f64::to_degrees).into()),
        }),
        SimEvent::Temperature(c) => filter.set_temperature(c),
        SimEvent::Accel(f) => filter.set_specific_force([f.x, f.y, f.z]),
        SimEvent::Fix(_) => {}
    });
    run.counters = *filter.counters();
    run.last = Some(filter.estimate());
    Ok(run)
}

/// Reads a fused recording's attitude, truth and GPS into memory and evaluates it; warnings
/// about the file go to `warn`.
///
/// # Errors
/// Unreadable file, or no `/ahrs/attitude` or `/truth/attitude` in it.
pub fn load(
    input: &Path,
    bias_tolerance_dps: f64,
    warn: impl FnMut(String),
) -> Result<Report, EvalError> {
    let mut fused = Vec::new();
    let mut truth = Vec::new();
    let mut gps = Vec::new();
    for item in Messages::open(input, warn)? {
        let Decoded { record, message } = item?;
        let t_ns = record.log_time_ns();
        match message {
            Some(Message::Attitude(a)) => fused.push(FusedSample {
                t_ns,
                attitude_deg: [a.yaw_deg, a.pitch_deg, a.roll_deg],
                bias_dps: [a.bias_p_dps, a.bias_q_dps, a.bias_r_dps],
                mode: a.mode,
                sigma_deg: a.sigma_deg,
            }),
            Some(Message::Truth(t)) => truth.push(TruthSample {
                t_ns,
                attitude_deg: [t.yaw_deg, t.pitch_deg, t.roll_deg],
                bias_dps: match (t.bias_p_dps, t.bias_q_dps, t.bias_r_dps) {
                    (Some(p), Some(q), Some(r)) => Some([p, q, r]),
                    _ => None,
                },
            }),
            Some(Message::GpsAttitude(g)) if g.valid => gps.push(t_ns),
            _ => {}
        }
    }
    if fused.is_empty() {
        return Err(EvalError::NoAttitude(input.to_owned()));
    }
    if truth.is_empty() {
        return Err(EvalError::NoTruth(input.to_owned()));
    }
    fused.sort_by_key(|f| f.t_ns);
    truth.sort_by_key(|t| t.t_ns);
    Ok(evaluate(&fused, &truth, &gps, bias_tolerance_dps))
}

/// A few lines a person reads.
#[must_use]
pub fn report_text(r: &Report) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let axes = |a: &Axes| format!("yaw {:.3}  pitch {:.3}  roll {:.3}", a.yaw, a.pitch, a.roll);
    let _ = writeln!(
        s,
        "aligned at {}",
        r.aligned_at_s
            .map_or("never".to_string(), |t| format!("{t:.1} s"))
    );
    let _ = writeln!(s, "aided rms °:      {}", axes(&r.aided.rms_deg));
    let _ = writeln!(s, "aided max °:      {}", axes(&r.aided.max_deg));
    let _ = writeln!(
        s,
        "bias converged (±{} °/s): {}",
        r.bias_tolerance_dps,
        r.bias_convergence_s
            .map_or("no".to_string(), |t| format!("at {t:.1} s"))
    );
    for o in &r.outages {
        let _ = writeln!(
            s,
            "GPS outage at {:.0} s for {:.0} s: max error °: {}",
            o.start_s,
            o.duration_s,
            axes(&o.max_error_deg)
        );
        for (k, e) in &o.error_deg_at {
            let _ = writeln!(
                s,
                "  {k:>4} s in: error {}  (1σ {})",
                axes(e),
                axes(&o.sigma_deg_at[k])
            );
        }
    }
    let _ = writeln!(s, "inside 1σ:        {}", axes(&r.within_1sigma));
    let _ = writeln!(s, "inside 2σ:        {}", axes(&r.within_2sigma));
    s
}
