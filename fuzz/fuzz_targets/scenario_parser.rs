//! cargo-fuzz target: the scenario parser on arbitrary text.
#![no_main]

#[path = "../bodies/scenario_parser.rs"]
mod body;

libfuzzer_sys::fuzz_target!(|data: &[u8]| body::scenario_parser(data));
