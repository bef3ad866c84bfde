//! Carrier-phase recordings: their `/gnss/phase` epochs and truth read for the solver, the
//! solutions judged against the truth, and a copy with the solved `/gps/attitude` written
//! (`glass-ahrs gnss solve`).

use crate::convert::phase_epoch;
use glass_core::Euler;
use glass_core::attitude::wrap_pi;
use glass_format::{
    Decoded, GpsAttitudeMsg, Message, Messages, RecordError, Topic, Writer, round_dp,
};
use glass_gnss::pipeline;
use glass_gnss::{Array, Sight};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a carrier-phase recording could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum CarrierError {
    /// Reading or writing failed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// No phases in it.
    #[error(
        "{0}: no /gnss/phase messages (record one with `sim --gps carrier-phase`, or convert a receiver log: docs/gnss.md)"
    )]
    NoPhases(PathBuf),
    /// Asked to write over its own input.
    #[error("{0}: gnss solve cannot write over its own input")]
    SameFile(PathBuf),
}

/// What a recording holds for the carrier-phase tools.
pub struct PhaseRecording {
    /// `(time s, array, sights)` per `/gnss/phase` epoch.
    pub epochs: Vec<(f64, Array, Vec<Sight>)>,
    /// `/truth/attitude`, `(time ns, attitude)`.
    pub truth: Vec<(u64, Euler)>,
}

/// Reads the `/gnss/phase` epochs and the truth of a recording, each in time order;
/// warnings go to `warn`.
///
/// # Errors
/// An unreadable file, or one without `/gnss/phase`.
pub fn read_phases(path: &Path, warn: impl FnMut(String)) -> Result<PhaseRecording, CarrierError> {
    let mut out = PhaseRecording {
        epochs: Vec::new(),
        truth: Vec::new(),
    };
    for item in Messages::open(path, warn)? {
        let Decoded { record, message } = item?;
        let t = record.log_time_ns();
        match message {
            Some(Message::GnssPhase(m)) => {
                let (array, sights) = phase_epoch(&m);
                out.epochs.push((t as f64 * 1e-9, array, sights));
            }
            Some(Message::Truth(m)) => out
                .truth
                .push((t, Euler::from_degrees(m.yaw_deg, m.pitch_deg, m.roll_deg))),
            _ => {}
        }
    }
    // In time order, whatever the file's (a stable sort keeps equal times as written).
    out.epochs.sort_by(|a, b| a.0.total_cmp(&b.0));
    out.truth.sort_by_key(|(t, _)| *t);
    if out.epochs.is_empty() {
        return Err(CarrierError::NoPhases(path.to_owned()));
    }
    Ok(out)
}

/// The truth nearest `t_ns`, within 60 ms.
#[must_use]
pub fn truth_at(truth: &[(u64, Euler)], t_ns: u64) -> Option<Euler> {
    let k = truth.partition_point(|(t, _)| *t < t_ns);
    [k.checked_sub(1), Some(k)]
        .into_iter()
        .flatten()
        .filter_map(|i| truth.get(i))
        .min_by_key(|(t, _)| t.abs_diff(t_ns))
        .filter(|(t, _)| t.abs_diff(t_ns) <= 60_000_000)
        .map(|(_, e)| *e)
}

/// How the solutions of a recording compare with its truth.
#[derive(Debug, Default, serde::Serialize)]
pub struct SolveSummary {
    /// `/gnss/phase` epochs.
    pub epochs: usize,
    /// Epochs solved (valid).
    pub valid: usize,
    /// Epochs flagged invalid.
    pub invalid: usize,
    /// The phase 1σ assumed, mm.
    pub phase_sigma_mm: f64,
    /// Valid epochs with a truth.
    pub compared: usize,
    /// RMS error `[yaw, pitch, roll]`, °.
    pub rms_deg: Option<[f64; 3]>,
    /// Largest error `[yaw, pitch, roll]`, ° (a wrong integer fix would be degrees).
    pub max_deg: Option<[f64; 3]>,
    /// RMS of the solver's own 1σ, °.
    pub sigma_rms_deg: Option<[f64; 3]>,
    /// Fraction of epochs with the truth inside the solver's 1σ, per axis.
    pub inside_1sigma: Option<[f64; 3]>,
    /// Mean normalised squared error (3 for an honest covariance).
    pub mean_nees: Option<f64>,
}

/// The `/gps/attitude` bodies of the solutions and how they compare with the truth.
#[must_use]
pub fn summarize(
    rec: &PhaseRecording,
    results: &[pipeline::EpochResult],
    sigma_m: f64,
    white_m: Option<f64>,
) -> (SolveSummary, BTreeMap<u64, GpsAttitudeMsg>) {
    let mut summary = SolveSummary {
        epochs: results.len(),
        phase_sigma_mm: sigma_m * 1e3,
        ..SolveSummary::default()
    };
    let (mut se, mut ss, mut inside, mut nees) = ([0.0; 3], [0.0; 3], [0usize; 3], 0.0);
    let mut max = [0.0f64; 3];
    let mut messages: BTreeMap<u64, GpsAttitudeMsg> = BTreeMap::new();
    for ((t, _, _), r) in rec.epochs.iter().zip(results) {
        let t_ns = (t * 1e9).round() as u64;
        let msg = if let Ok(sol) = r {
            {
                summary.valid += 1;
                let e = sol.euler();
                let sigma = sol.sigma_euler();
                if let Some(truth) = truth_at(&rec.truth, t_ns) {
                    summary.compared += 1;
                    let err = [
                        wrap_pi(e.yaw_rad - truth.yaw_rad),
                        e.pitch_rad - truth.pitch_rad,
                        wrap_pi(e.roll_rad - truth.roll_rad),
                    ];
                    for i in 0..3 {
                        se[i] += err[i] * err[i];
                        max[i] = max[i].max(err[i].abs());
                        ss[i] += sigma[i] * sigma[i];
                        inside[i] += usize::from(err[i].abs() <= sigma[i]);
                    }
                    let d = (truth.to_quaternion().inverse() * sol.attitude).scaled_axis();
                    if let Some(inv) = sol.cov_body.try_inverse() {
                        nees += (d.transpose() * inv * d)[(0, 0)];
                    }
                }
                let d = e.to_degrees_normalized();
                GpsAttitudeMsg {
                    yaw_deg: round_dp(d[0], 4),
                    pitch_deg: round_dp(d[1], 4),
                    roll_deg: round_dp(d[2], 4),
                    valid: true,
                    sigma_deg: Some(sigma.map(|s| round_dp(s.to_degrees(), 4).max(1e-4))),
                    slow_sigma_deg: white_m
                        .map(|w| sol.slow_sigma_euler(w).map(|s| round_dp(s.to_degrees(), 4))),
                }
            }
        } else {
            summary.invalid += 1;
            GpsAttitudeMsg {
                yaw_deg: 0.0,
                pitch_deg: 0.0,
                roll_deg: 0.0,
                valid: false,
                sigma_deg: None,
                slow_sigma_deg: None,
            }
        };
        messages.insert(t_ns, msg);
    }
    if summary.compared > 0 {
        let n = summary.compared as f64;
        summary.rms_deg = Some(se.map(|v| (v / n).sqrt().to_degrees()));
        summary.max_deg = Some(max.map(f64::to_degrees));
        summary.sigma_rms_deg = Some(ss.map(|v| (v / n).sqrt().to_degrees()));
        summary.inside_1sigma = Some(inside.map(|v| v as f64 / n));
        summary.mean_nees = Some(nees / n);
    }
    (summary, messages)
}

/// Copies `input` to `output` with its `/gps/attitude` replaced by `solved` (keyed by time);
/// warnings go to `warn`.
///
/// # Errors
/// Unreadable input, unwritable output, or the two the same file.
pub fn write_solved(
    input: &Path,
    output: &Path,
    solved: &BTreeMap<u64, GpsAttitudeMsg>,
    warn: impl FnMut(String),
) -> Result<(), CarrierError> {
    if input == output {
        return Err(CarrierError::SameFile(output.to_owned()));
    }
    let mut w = Writer::create(output, &BTreeMap::new())?;
    let mut pending = solved.iter().peekable();
    for item in Messages::open(input, warn)? {
        let rec = item?.record;
        if rec.topic_name() == Topic::GpsAttitude.name() {
            continue;
        }
        w.copy(&rec.raw)?;
        if rec.topic_name() == Topic::GnssPhase.name() {
            // Its solution right after it, at the same time.
            while let Some((t, m)) = pending.next_if(|(t, _)| **t <= rec.log_time_ns()) {
                w.write(*t, &Message::GpsAttitude(*m))?;
            }
        }
    }
    for (t, m) in pending {
        w.write(*t, &Message::GpsAttitude(*m))?;
    }
    w.finish()?;
    Ok(())
}
