//! libFuzzer target: arbitrary bytes through the wire decoders and
//! `WireReceiver` (see `src/wire_case.rs` for the input's layout and what is
//! asserted). Run: `cargo +nightly fuzz run wire_decode` (see README.md).

#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = selfi_fuzz::wire_case::run(data);
});
