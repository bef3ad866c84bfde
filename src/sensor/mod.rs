//! Live sensors on serial ports: framing ([`framing`]), decoding ([`decode`]).
//!
//! Every port is decoded for every supported protocol: a u-blox receiver sends attitude
//! (NAV-ATT, NAV-RELPOSNED) and ESF-RAW gyro samples on one port, next to NMEA lines.

pub mod decode;
pub mod framing;
pub mod live;
pub mod mount;
pub mod port;
