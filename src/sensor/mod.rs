//! Live sensors on serial ports: framing ([`framing`]), decoding ([`decode`]), the
//! aircraft file ([`mount`]), NMEA position and velocity paired into fixes ([`fix`]), the
//! session ([`live`]), the port threads ([`port`]) and what
//! drives the session from them ([`drive`]); the `level` averaging ([`level`]) and the
//! page's controls of a live box ([`control`]).
//!
//! Every port is decoded for every supported protocol: a u-blox receiver sends attitude
//! (NAV-ATT, NAV-RELPOSNED) and ESF-RAW gyro samples on one port, next to NMEA lines.

mod clock;
pub mod control;
pub mod decode;
pub mod drive;
pub mod fix;
pub mod framing;
pub mod level;
pub mod live;
pub mod mount;
mod mount_check;
pub mod phase;
pub mod port;
pub mod status;
