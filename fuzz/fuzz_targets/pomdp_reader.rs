//! The `.POMDP` reader: any text is refused with an error, or read into a
//! model that writes back to text reading to the same model.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pomdp_core::{ReadOptions, parse_pomdp, parse_pomdp_with, write_pomdp};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    // A small budget: the fuzzer's inputs must not exhaust its memory.
    let options = ReadOptions {
        memory_budget: 64 << 20,
    };
    if let Ok(parsed) = parse_pomdp_with(&text, "fuzz.pomdp", &options) {
        let model = parsed.model;
        let back = parse_pomdp(&write_pomdp(&model), "back.pomdp").expect("a written model reads back");
        let back = back.model;
        assert_eq!(
            (back.num_states(), back.num_actions(), back.num_observations()),
            (model.num_states(), model.num_actions(), model.num_observations())
        );
        assert_eq!(back.discount(), model.discount());
    }
});
