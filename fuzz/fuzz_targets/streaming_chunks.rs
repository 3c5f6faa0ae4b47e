//! The streaming decoder's output does not depend on how the input is chunked (STYLE §5, after
//! image-png): the first byte picks chunk sizes, the rest is the stream. Both decodings must give
//! the same frames and the same outcome.
#![no_main]

use fba_codec::{Decoded, Limits, StreamingDecoder};
use libfuzzer_sys::fuzz_target;

fn run(data: &[u8], chunk: usize) -> (Vec<fba_core::BapFrame>, bool) {
    let limits = Limits { max_frames: 20_000, ..Limits::default() };
    let mut dec = StreamingDecoder::with_limits(limits);
    let mut frames = Vec::new();
    for piece in data.chunks(chunk.max(1)) {
        let mut rest = piece;
        loop {
            match dec.update(rest) {
                Ok((used, ev)) => {
                    rest = &rest[used..];
                    match ev {
                        Decoded::Frame(_) => frames.push(dec.frame().clone()),
                        Decoded::End => return (frames, true),
                        Decoded::NeedMoreData if rest.is_empty() => break,
                        Decoded::NeedMoreData => {}
                    }
                }
                Err(_) => return (frames, false),
            }
        }
    }
    (frames, dec.finish().is_ok())
}

fuzz_target!(|data: &[u8]| {
    let Some((&sel, stream)) = data.split_first() else { return };
    let whole = run(stream, stream.len().max(1));
    let chunked = run(stream, 1 + (sel as usize % 17));
    assert_eq!(whole, chunked, "chunking changed the output");
});
