//! cargo-fuzz target: the event-log reader on arbitrary bytes.
#![no_main]

#[path = "../bodies/log_reader.rs"]
mod body;

libfuzzer_sys::fuzz_target!(|data: &[u8]| body::log_reader(data));
