//! The networked virtual environment (Capin & Thalmann §5): every participant's client sends its
//! coded BAPs to a relay, which passes them to the other participants of its room.
//!
//! * [`frame`]: the versioned wire protocol (docs/PROTOCOL.md), checked before parsing.
//! * [`token`]: room access tokens (HMAC-SHA256 over room, name and expiry).
//! * [`config`]: every limit as a named constant and a [`Config`] field; the error codes.
//! * [`server::run`]: a relay node on a listener until a shutdown signal — rooms, fan-out to
//!   bounded per-subscriber queues, join from each publisher's latest intra plane, drops up to
//!   the next intra plane, per-subscriber re-encoding, the browsers' pose feed, `/stats`, and
//!   with [`Config::nats_url`] scale-out over NATS.
//! * [`client`]: a client of the protocol (the CLI's `fba client` and `fba loadtest`, tests).
//! * [`viewer`]: the hook through which `fba serve` gives the relay its browser viewer (static
//!   files, a body per participant, a binary pose record per frame) without the relay knowing
//!   about skeletons (ARCHITECTURE.md, rules of direction).
//!
//! The relay relays bytes: it reads a plane's flags, never its bits, except to decode a
//! publisher's stream for a viewer or a re-encode.
//!
//! ```
//! use fba_relay::{frame, token};
//!
//! let secret = b"a secret of sixteen bytes or more";
//! let t = token::issue(secret, "lobby", "ann", token::now_secs() + 60);
//! assert!(token::verify(secret, &t, "lobby", "ann", token::now_secs()).is_ok());
//! let hello = frame::ClientMsg::Hello(frame::Hello {
//!     room: "lobby".into(),
//!     name: "ann".into(),
//!     token: t,
//!     wants: frame::Wants::AS_PUBLISHED,
//! });
//! let bytes = frame::encode_client(&hello);
//! assert_eq!(frame::parse_client(&bytes, 1 << 16).unwrap(), hello);
//! ```
#![forbid(unsafe_code)]

pub mod client;
pub mod config;
mod connection;
pub mod frame;
mod nats;
mod room;
pub mod server;
pub mod token;
pub mod viewer;

pub use config::Config;
pub use server::run;
