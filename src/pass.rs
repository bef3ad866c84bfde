//! One pass of the filter over a recording, as fast as it reads: `fuse` (every input
//! message plus `/ahrs/attitude` and `/ahrs/pose`) and `replay --text`.
//!
//! See [`pass`]; the recording is read by [`Messages`], so warnings about the file and
//! undecodable messages are reported once, as by every other command.

use crate::replay::ReplayError;
use crate::sensor::mount::Aircraft;
use glass_core::{Ahrs, Counters, Estimate, FilterOptions};
use glass_format::convert::{feed, in_aircraft_axes, recorded_profile};
use glass_format::{
    AttitudeMsg, Decoded, Message, Messages, POSE_TOPIC, Record, RecordError, Topic, Writer,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a pass stopped: the reasons a replay stops (an unreadable recording, a noise model
/// that admits no gain), or `fuse` asked to write over its own input.
#[derive(Debug, thiserror::Error)]
pub enum PassError {
    /// Reading, writing or the filter's design failed.
    #[error(transparent)]
    Replay(#[from] ReplayError),
    /// `fuse` was asked to write over its own input.
    #[error("{0}: fuse cannot write over its own input")]
    SameFile(PathBuf),
}

impl From<RecordError> for PassError {
    fn from(e: RecordError) -> Self {
        Self::Replay(ReplayError::Record(e))
    }
}

/// Counts of what a pass over a recording did, for the closing summary line.
#[derive(Debug, Default)]
pub struct PassSummary {
    /// Messages read.
    pub messages: u64,
    /// Messages of known topics that could not be decoded, per topic.
    pub undecodable: BTreeMap<String, u64>,
    /// The filter's counters.
    pub counters: Counters,
    /// Previous `/ahrs/attitude` messages dropped (replaced by the new fusion).
    pub replaced_attitude: u64,
    /// Warnings the reader gave about the file (reported as they came).
    pub warnings: u64,
    /// With `--estimate-delay`: the GPS attitude's delay estimated at the end and its 1σ,
    /// s (`Some(None)`: not pinned by the recording's turning).
    pub delay_estimate: Option<Option<(f64, f64)>>,
    /// With the g-sensitivity states: the `G` learnt by the end, rad/s per m/s² (row: gyro
    /// axis, column: specific-force axis).
    pub g_sensitivity: Option<[[f64; 3]; 3]>,
    /// With the mounting states: the mounting angles `[x, y, z]` learnt by the end, rad.
    pub mounting: Option<[f64; 3]>,
    /// With the slow-error states: the fixes' slow error they estimate at the end,
    /// `[yaw, pitch, roll]`, rad.
    pub slow_error: Option<[f64; 3]>,
    /// With the motion noise adapted per axis: each body axis' variance factor at the end.
    pub motion_axis_scale: Option<[f64; 3]>,
    /// [`glass_core::Ahrs::motion_level`] at the end.
    pub motion_level: Option<f64>,
}

impl std::fmt::Display for PassSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = &self.counters;
        write!(
            f,
            "{} messages; gyro: {} used, {} non-finite, {} out of order, {} gaps; GPS: {} fused, {} gated out, {} invalid, {} non-finite, {} stale; {} resets",
            self.messages,
            c.gyro_samples,
            c.gyro_non_finite,
            c.gyro_out_of_order,
            c.gyro_gaps,
            c.gps_accepted,
            c.gps_gated,
            c.gps_invalid,
            c.gps_non_finite,
            c.gps_stale,
            c.resets
        )?;
        if c.gps_widened > 0 {
            write!(
                f,
                "; {} fused after widening the covariance on their evidence",
                c.gps_widened
            )?;
        }
        for (topic, n) in &self.undecodable {
            write!(f, "; {n} undecodable {topic} messages skipped")?;
        }
        if self.warnings > 0 {
            write!(f, "; {} warnings about the file (see above)", self.warnings)?;
        }
        match self.delay_estimate {
            Some(Some((d, sigma))) => write!(
                f,
                "; GPS delay estimated {:.1} ± {:.1} ms",
                d * 1e3,
                sigma * 1e3
            )?,
            Some(None) => write!(f, "; GPS delay not estimated (too little turning)")?,
            None => {}
        }
        if let Some(g) = &self.g_sensitivity {
            let dps_per_g = |x: f64| x.to_degrees() * glass_core::STANDARD_GRAVITY_MPS2;
            let rows: Vec<String> = g
                .iter()
                .map(|row| {
                    format!(
                        "{:.3} {:.3} {:.3}",
                        dps_per_g(row[0]),
                        dps_per_g(row[1]),
                        dps_per_g(row[2])
                    )
                })
                .collect();
            write!(
                f,
                "; g-sensitivity learnt, °/s/g (rows p, q, r): {}",
                rows.join(" / ")
            )?;
        }
        if let Some(m) = &self.mounting {
            let trim = crate::sensor::mount::trim_for_mounting(*m);
            write!(
                f,
                "; gyro mounting learnt {:.2} / {:.2} / {:.2}° (about x / y / z; as the aircraft file's [gyro] trim_deg, yaw / pitch / roll: {:.2} / {:.2} / {:.2})",
                m[0].to_degrees(),
                m[1].to_degrees(),
                m[2].to_degrees(),
                trim[0],
                trim[1],
                trim[2]
            )?;
        }
        if let Some([x, y, z]) = &self.motion_axis_scale {
            write!(
                f,
                "; motion noise per axis at the end ×{x:.2} / ×{y:.2} / ×{z:.2} (variance, x / y / z)"
            )?;
        }
        if let Some(level) = self.motion_level {
            write!(f, "; motion noise level at the end ×{level:.3} (variance)")?;
        }
        if let Some(c) = &self.slow_error {
            write!(
                f,
                "; GPS slow error at the end {:.3} / {:.3} / {:.3}° (yaw / pitch / roll)",
                c[0].to_degrees(),
                c[1].to_degrees(),
                c[2].to_degrees()
            )?;
        }
        if self.replaced_attitude > 0 {
            write!(
                f,
                "; {} earlier /ahrs/attitude and /ahrs/pose messages replaced",
                self.replaced_attitude
            )?;
        }
        Ok(())
    }
}

/// What a pass over a recording hands on, in order.
pub enum PassEvent {
    /// An input message (not an earlier `/ahrs/attitude` or `/ahrs/pose`), to keep.
    Record(Record),
    /// The estimate after the gyro sample at this time, ns.
    Attitude(u64, Estimate),
}

/// A message in the unit's and the array's axes turned into the aircraft's by its file,
/// as `live` turns what the serial sensors send: the gyro and the accelerometer by
/// `[gyro]`, the GPS attitude and a baseline's direction by `[antenna]`.
#[must_use]
pub fn turned(aircraft: &Aircraft, msg: &Message) -> Message {
    let turn = |v: [f64; 3]| {
        let b = aircraft.gyro_to_body(&v);
        [b.x, b.y, b.z]
    };
    match msg {
        Message::Gyro(g) => {
            let [p, q, r] = turn([g.p_dps, g.q_dps, g.r_dps]);
            Message::Gyro(glass_format::GyroMsg {
                p_dps: p,
                q_dps: q,
                r_dps: r,
            })
        }
        Message::Accel(a) => {
            let [x, y, z] = turn([a.x_mps2, a.y_mps2, a.z_mps2]);
            Message::Accel(glass_format::AccelMsg {
                x_mps2: x,
                y_mps2: y,
                z_mps2: z,
            })
        }
        Message::GpsAttitude(g) => {
            let array = glass_core::Euler {
                yaw_rad: g.yaw_deg.to_radians(),
                pitch_rad: g.pitch_deg.to_radians(),
                roll_rad: g.roll_deg.to_radians(),
            };
            let [yaw_deg, pitch_deg, roll_deg] =
                aircraft.attitude_to_body(&array).to_degrees_normalized();
            Message::GpsAttitude(glass_format::GpsAttitudeMsg {
                yaw_deg,
                pitch_deg,
                roll_deg,
                ..*g
            })
        }
        Message::GpsBaseline(b) => Message::GpsBaseline(glass_format::GpsBaselineMsg {
            body: aircraft.array_to_body(&b.body),
            ..*b
        }),
        other => other.clone(),
    }
}

/// Runs the filter over every message, giving `sink` every input record and, after each
/// gyro sample, the estimate. The filter is made at the first gyro sample, with the
/// profile its channel names. With `aircraft`, the sensors are turned into the aircraft's
/// axes by it first ([`turned`]: a recording of the units' own axes, another tool's log, a
/// bench test); a recording that says it is in the aircraft's axes already (the box's own)
/// is refused with one.
///
/// # Errors
/// Unreadable input, a noise model that admits no gain, the sink's error, and
/// [`ReplayError::AlreadyInAircraftAxes`].
pub fn pass<W: FnMut(String)>(
    messages: &mut Messages<W>,
    options: &FilterOptions,
    aircraft: Option<&Aircraft>,
    mut sink: impl FnMut(PassEvent) -> Result<(), RecordError>,
) -> Result<PassSummary, PassError> {
    let mut filter: Option<Ahrs> = None;
    let mut summary = PassSummary::default();
    let path = messages.path().to_owned();
    for item in messages.by_ref() {
        let Decoded { record, message } = item?;
        summary.messages += 1;
        if matches!(message, Some(Message::Attitude(_))) || record.topic_name() == POSE_TOPIC {
            summary.replaced_attitude += 1;
            continue;
        }
        let t = record.log_time_ns();
        if filter.is_none() && matches!(message, Some(Message::Gyro(_))) {
            if aircraft.is_some() && in_aircraft_axes(&record) {
                return Err(ReplayError::AlreadyInAircraftAxes(path).into());
            }
            let config = options.config(recorded_profile(&record));
            filter = Some(Ahrs::new(config).map_err(|source| ReplayError::Gain {
                path: path.clone(),
                source,
            })?);
        }
        sink(PassEvent::Record(record))?;
        let message = match (aircraft, message) {
            (Some(a), Some(m)) => Some(turned(a, &m)),
            (_, m) => m,
        };
        if let (Some(f), Some(msg)) = (filter.as_mut(), message.as_ref())
            && feed(f, t, msg)
        {
            sink(PassEvent::Attitude(t, f.estimate()))?;
        }
    }
    summary.warnings = messages.warnings();
    summary.undecodable.clone_from(messages.undecodable());
    if let Some(f) = &filter {
        summary.counters = *f.counters();
        summary.delay_estimate = f.config().estimate_delay.then(|| f.delay_estimate());
        summary.g_sensitivity = f.g_sensitivity_estimate();
        summary.mounting = f.mounting_estimate();
        summary.slow_error = f.slow_error_estimate();
        summary.motion_axis_scale = f.motion_axis_scale();
        summary.motion_level = f.motion_level();
    }
    Ok(summary)
}

/// Interval between `/ahrs/pose` messages, ns (10 Hz: enough for a 3-D view).
pub const POSE_INTERVAL_NS: u64 = 100_000_000;

/// `fuse`: copies every message of `input` to `output` and adds `/ahrs/attitude` after each
/// gyro sample, and `/ahrs/pose` for Foxglove at up to 10 Hz. An `/ahrs/attitude` or
/// `/ahrs/pose` already in the input is replaced. Warnings go to `warn`; `progress` is told
/// the bytes read so far.
///
/// # Errors
/// Unreadable input, unwritable output.
pub fn fuse(
    input: &Path,
    output: &Path,
    options: &FilterOptions,
    warn: impl FnMut(String),
    progress: impl FnMut(u64),
) -> Result<PassSummary, PassError> {
    fuse_in(input, output, options, None, warn, progress)
}

/// [`fuse`], the sensors turned into the aircraft's axes by `aircraft` first
/// ([`pass`]); the output keeps the input's messages as they were.
///
/// # Errors
/// As [`fuse`]'s and [`pass`]'s; on any, `output` is left as it was.
pub fn fuse_in(
    input: &Path,
    output: &Path,
    options: &FilterOptions,
    aircraft: Option<&Aircraft>,
    warn: impl FnMut(String),
    mut progress: impl FnMut(u64),
) -> Result<PassSummary, PassError> {
    if input == output {
        return Err(PassError::SameFile(output.to_owned()));
    }
    let mut messages = Messages::open(input, warn)?;
    // Reading, decoding, fusing and laying out records here; the writer compresses and
    // writes chunks on a thread of its own.
    let mut w = Writer::create(output, &BTreeMap::new())?;
    let mut next_pose_ns = 0u64;
    let summary = pass(&mut messages, options, aircraft, |event| {
        match event {
            PassEvent::Record(rec) => {
                progress(rec.offset);
                w.copy(&rec.raw)?;
            }
            PassEvent::Attitude(t, est) => {
                w.write_encoded(
                    t,
                    Topic::Attitude,
                    &AttitudeMsg::from_estimate(&est).to_json(),
                )?;
                // Foxglove's 3-D view at up to 10 Hz.
                if t >= next_pose_ns {
                    next_pose_ns = t + POSE_INTERVAL_NS;
                    w.write_pose(t, &est.attitude.to_quaternion())?;
                }
            }
        }
        Ok(())
    })?;
    w.finish()?;
    Ok(summary)
}
