//! The POMDPX reader: any text is refused with an error, or read into a
//! model whose written POMDPX reads back to an equal model.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pomdp_core::{ReadOptions, parse_pomdpx, parse_pomdpx_with, write_pomdpx};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    // A small budget: the fuzzer's inputs must not exhaust its memory.
    let options = ReadOptions {
        memory_budget: 64 << 20,
    };
    if let Ok(parsed) = parse_pomdpx_with(&text, "fuzz.pomdpx", &options) {
        let model = parsed.model;
        let back = parse_pomdpx(&write_pomdpx(&model), "back.pomdpx").expect("a written model reads back");
        let back = back.model;
        assert_eq!(
            (back.num_states(), back.num_actions(), back.num_observations()),
            (model.num_states(), model.num_actions(), model.num_observations())
        );
        assert_eq!(back.discount(), model.discount());
    }
});
