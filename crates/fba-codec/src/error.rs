//! Errors of the codec: public categories, detail in the message (STYLE §3).

use fba_core::BapId;

/// Why a stream could not be decoded.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// A syntax element has a value the standard does not allow.
    #[error("malformed {element} at bit {bit}{}", detail_suffix(.detail))]
    Malformed {
        /// The syntax element, by its name in the standard (`bap_mask_type`, `marker_bit`).
        element: &'static str,
        /// Absolute bit offset of the element in the stream.
        bit: u64,
        /// What was wrong, when there is more to say.
        detail: Option<String>,
    },
    /// Valid syntax that fba does not decode (yet).
    #[error("unsupported {what} at bit {bit}")]
    Unsupported {
        /// What is not supported.
        what: &'static str,
        /// Absolute bit offset.
        bit: u64,
    },
    /// The stream needs more resources than the decoder's [`Limits`](crate::Limits) allow.
    #[error("limit exceeded: {what} at bit {bit}")]
    Limit {
        /// Which limit.
        what: &'static str,
        /// Absolute bit offset.
        bit: u64,
    },
    /// The input ended inside a plane or before the end code.
    #[error("truncated stream: {what} at bit {bit}")]
    Truncated {
        /// What was being read.
        what: &'static str,
        /// Absolute bit offset where the data ran out.
        bit: u64,
    },
    /// Reading the input failed.
    #[error("read error: {0}")]
    Io(#[from] std::io::Error),
}

fn detail_suffix(d: &Option<String>) -> String {
    d.as_ref().map(|d| format!(": {d}")).unwrap_or_default()
}

impl DecodeError {
    pub(crate) fn malformed(element: &'static str, bit: u64) -> DecodeError {
        DecodeError::Malformed {
            element,
            bit,
            detail: None,
        }
    }
    pub(crate) fn malformed_because(
        element: &'static str,
        bit: u64,
        detail: String,
    ) -> DecodeError {
        DecodeError::Malformed {
            element,
            bit,
            detail: Some(detail),
        }
    }
}

/// Why frames could not be encoded.
#[derive(Debug, thiserror::Error)]
pub enum EncodeError {
    /// A configuration value is outside what the syntax can carry.
    #[error("invalid encoder configuration: {0}")]
    Config(String),
    /// The input cannot be coded, even with the encoder's remedies.
    #[error("cannot encode frame {frame}: {reason}")]
    Input {
        /// Frame number of the offending frame.
        frame: u32,
        /// What went wrong.
        reason: String,
    },
    /// A BAP value is too large for any quantiser (beyond ±2^31 after reconstruction).
    #[error("value of {bap} in frame {frame} is out of the codable range")]
    Value {
        /// The BAP.
        bap: BapId,
        /// The frame.
        frame: u32,
    },
}
