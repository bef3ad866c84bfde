//! `glass-ahrs sim`: a simulated flight written as a recording, with its truth.

use crate::convert::sim_messages;
use glass_format::{RecordError, Writer, WriterOptions};
use glass_sim::{SimError, SimEvent, SimOptions, Simulator};
use std::collections::BTreeMap;
use std::path::Path;

/// Why a simulation could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    /// The options do not fit together.
    #[error(transparent)]
    Options(#[from] SimError),
    /// The recording could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
}

/// Simulates `opts` into a recording at `path`.
///
/// # Errors
/// Bad options or an I/O failure.
pub fn write_simulation(opts: &SimOptions, path: &Path) -> Result<(), SimulateError> {
    write_simulation_with(opts, path, WriterOptions::default())
}

/// [`write_simulation`] with the writer's chunking options.
///
/// # Errors
/// Bad options or an I/O failure.
pub fn write_simulation_with(
    opts: &SimOptions,
    path: &Path,
    options: WriterOptions,
) -> Result<(), SimulateError> {
    let sim = Simulator::new(*opts)?;
    let mut meta = BTreeMap::new();
    meta.insert("gyro_profile".to_string(), opts.gyro.name().to_string());
    meta.insert("scenario".to_string(), opts.scenario.name().to_string());
    meta.insert("seed".to_string(), opts.seed.to_string());
    if let Some(c) = opts.gps.carrier_phase {
        meta.insert("installation".to_string(), c.installation.to_string());
    }
    let mut w = Writer::create_with(path, &meta, options)?;
    let mut result = Ok(());
    sim.run(|t_ns, ev| {
        if result.is_err() {
            return;
        }
        result = match &ev {
            // With its Foxglove location.
            SimEvent::Fix(f) => w.write_fix(t_ns, f),
            _ => sim_messages(&ev)
                .iter()
                .flatten()
                .try_for_each(|msg| w.write(t_ns, msg)),
        };
    });
    result?;
    w.finish()?;
    Ok(())
}
