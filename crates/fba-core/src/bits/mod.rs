//! Bits of the FBA elementary stream: MSB first, exact bit positions.
//!
//! * [`BitWriter`] / [`BitReader`]: fixed-length fields.
//! * [`EmulationGuard`] / [`EmulationReader`]: the start-code emulation rule of arithmetic
//!   segments — after 22 consecutive `0` bits the writer inserts a `1`, and the reader drops it
//!   (`spec/MPEG4_BODY.md` §3.4, DECISIONS §9 *Stuffing*).
//! * [`start_code`]: start code values, `next_start_code()` stuffing and the rule for taking a
//!   start code at a plane boundary (DECISIONS §9 *Start-code alignment*).
//! * [`BitSink`]: where an entropy coder puts its bits; [`BitCounter`] only counts them, which
//!   is what rate control prices candidates with.

mod emulation;
mod reader;
pub mod start_code;
mod writer;

pub use emulation::{EmulationGuard, EmulationReader, SegmentEnd, ZERO_RUN_LIMIT};
pub use reader::{BitReader, EndOfData, WINDOW_BITS};
pub use writer::{BitCounter, BitSink, BitWriter};
