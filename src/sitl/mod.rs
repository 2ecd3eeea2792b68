//! The MAVLink SITL vehicle (`morphwing serve`): a PX4-flavoured MAVLink 2
//! autopilot on UDP whose onboard QNPAS guidance turns attitude targets into
//! morph and surface commands, flying the full nonlinear model.
//!
//! - [`vehicle`]: one vehicle as a pure state machine (messages in and out,
//!   one guidance tick at a time; no sockets, no clock).
//! - [`server`]: links, pacing (real time, speed-up, lockstep), tlog.
//! - [`wire`]: framing, CRC and signing on datagrams, never panicking on
//!   what a peer sends.
//! - [`params`]: the parameter table.
//! - [`timer`]: sub-millisecond wakeups for vehicles at speed-up.
//! - [`udp`]: socket receive buffers and the kernel's drop counts.
//! - [`dialect`]: the generated morphwing dialect (common.xml + ours).

pub use morphwing_dialect as dialect;

pub mod client;
pub mod params;
pub mod server;
pub mod timer;
pub mod udp;
pub mod vehicle;
pub mod wire;
