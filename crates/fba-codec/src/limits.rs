//! Explicit bounds on what a decoder will spend on one stream (STYLE §2).

/// Resource limits of the decoder. Every limit is checked before the resource is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest `skip_frames` count of one plane (each skipped frame is output as a repeat).
    pub max_skip_frames: u32,
    /// Largest user-data payload, in bytes (placement records are about 40 bytes).
    pub max_user_data_bytes: usize,
    /// Most bytes the streaming decoder buffers while waiting for the end of one plane.
    pub max_buffered_bytes: usize,
    /// Most frames one stream may produce (repeats included).
    pub max_frames: u64,
}

/// Default for [`Limits::max_skip_frames`]: one hour at 60 fps.
pub const DEFAULT_MAX_SKIP_FRAMES: u32 = 216_000;
/// Default for [`Limits::max_user_data_bytes`].
pub const DEFAULT_MAX_USER_DATA_BYTES: usize = 64 * 1024;
/// Default for [`Limits::max_buffered_bytes`]: far above the largest plane (an intra plane with
/// all 296 BAPs at the widest ranges is under 2 KiB) plus the largest user data.
pub const DEFAULT_MAX_BUFFERED_BYTES: usize = 1024 * 1024;
/// Default for [`Limits::max_frames`]: a day at 60 fps.
pub const DEFAULT_MAX_FRAMES: u64 = 5_184_000;

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_skip_frames: DEFAULT_MAX_SKIP_FRAMES,
            max_user_data_bytes: DEFAULT_MAX_USER_DATA_BYTES,
            max_buffered_bytes: DEFAULT_MAX_BUFFERED_BYTES,
            max_frames: DEFAULT_MAX_FRAMES,
        }
    }
}
