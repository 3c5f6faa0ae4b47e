//! Encoder and decoder of the MPEG-4 FBA elementary stream, body animation: predictive mode and
//! segment mode.
//!
//! A stream (`.fba`) is `fba_object_start_code`, then one *plane* per frame, then the end code
//! (`spec/MPEG4_BODY.md` §3). An *intra* plane carries `bap_quant`, the mask of coded BAPs (24
//! groups), the value ranges and every coded BAP's quantised value; a *P* plane carries the
//! quantised difference to the decoder's previous reconstruction. All values go through the
//! adaptive arithmetic coder ([`arith`]).
//!
//! * [`Encoder`] / [`encode`]: frames in, bytes out, with the remedies of DECISIONS §5 and §9 for
//!   values the syntax cannot hold.
//! * [`StreamingDecoder`] (push) and [`Decoder`] (pull) / [`decode`]: bytes in, frames out,
//!   identical however the input is chunked; every error names the syntax element and the bit.
//! * [`quant`]: `bap_pred_scale`, steps, the quantiser and the 5-bit ranges.
//! * [`syntax`]: the fixed-length headers. [`placement`]: fba's root re-basing records (§1b).
//! * [`segment`]: segment mode (`coding_type = 1`), 16-frame DCT segments with VLC-coded
//!   coefficients: [`segment::SegmentEncoder`]; the decoders above read both modes.
//!
//! ```
//! use fba_codec::{EncoderConfig, decode, encode};
//! use fba_core::{BapFrame, BapId};
//!
//! let knee = BapId::from_name("l_knee_flexion").unwrap();
//! let frames: Vec<BapFrame> = (0..25)
//!     .map(|i| {
//!         let mut f = BapFrame::new(i);
//!         f.set(knee, (i as i32) * 3000);
//!         f
//!     })
//!     .collect();
//! let cfg = EncoderConfig { bap_quant: 1, ..Default::default() };
//! let (bytes, _report) = encode(&frames, &cfg).unwrap();
//! let back = decode(&bytes).unwrap();
//! let step = fba_codec::quant::qstep(knee, 1) as i32;
//! for (a, b) in frames.iter().zip(&back.frames) {
//!     assert!((a.get(knee).unwrap() - b.get(knee).unwrap()).abs() <= step / 2);
//! }
//! ```
#![forbid(unsafe_code)]

pub mod arith;
mod decoder;
mod encoder;
mod error;
mod limits;
pub mod placement;
pub mod planes;
pub mod quant;
pub mod segment;
pub mod syntax;

pub use decoder::{
    Decoded, DecodedStream, Decoder, FrameInfo, IntraInfo, PlaneInfo, READ_CHUNK, StreamStats,
    StreamingDecoder, decode,
};
pub use encoder::{
    DEFAULT_BAP_QUANT, DEFAULT_FRAME_RATE, DEFAULT_INTRA_SECONDS, EncodeReport, Encoder,
    EncoderConfig, JOINT_MAX_QUANT, RATE_CARRY, RATE_PERIOD_SECONDS, Sensitivity, SensitivityRef,
    encode, worst_window_kbps,
};
pub use error::{DecodeError, EncodeError};
pub use limits::Limits;
