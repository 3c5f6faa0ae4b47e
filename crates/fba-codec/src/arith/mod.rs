//! The adaptive arithmetic coder of the FBA stream (H.263 Annex E "SAC" style).
//!
//! `spec/MPEG4_BODY.md` §3.4, DECISIONS §9: a 16-bit register (`top` 65535, quarter points
//! 16384 / 32768 / 49152), descending cumulative frequency tables with the total in `cumul[0]`,
//! symbol `k` on `[cumul[k+1], cumul[k])`, models rescaled when the total reaches 16383, a flush
//! of at least two bits per segment, the 22-zero stuffing rule and a 14-bit rewind in the decoder.
//!
//! * [`model`]: [`UniformModel`] (intra symbols: fresh and never adapted) and [`AdaptiveModel`]
//!   (inter symbols: adapted after every symbol).
//! * [`ArithEncoder`] writes into any [`BitSink`](fba_core::bits::BitSink): a
//!   [`BitWriter`](fba_core::bits::BitWriter) for real, a
//!   [`BitCounter`](fba_core::bits::BitCounter) to price a choice. Its state is `Copy`, so a
//!   checkpoint is a copy and a rollback is a copy back (plus truncating the writer).
//! * [`ArithDecoder`] reads a [`BitReader`](fba_core::bits::BitReader).

mod decoder;
mod encoder;
pub mod model;

pub use decoder::{ArithDecoder, SegmentError};
pub use encoder::ArithEncoder;
pub use model::{AdaptiveModel, Model, UniformModel};

/// Register top (MPEG4_BODY §3.4).
pub const TOP: u32 = 65_535;
/// First quarter.
pub const Q1: u32 = 16_384;
/// Half.
pub const Q2: u32 = 32_768;
/// Third quarter.
pub const Q3: u32 = 49_152;
/// Largest cumulative frequency; a model whose total reaches it is halved before the next update.
pub const MAX_CUMUL: u32 = 16_383;
/// Bits the decoder reads ahead of the bits it has used: it rewinds this many at a segment's end.
pub const REWIND_BITS: u64 = 14;
/// Bits of the register.
pub const REGISTER_BITS: u32 = 16;
