//! The RON model reader: any text is refused with an error, or read into
//! a model that writes back to RON reading to the same sizes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pomdp_core::{ReadOptions, parse_ron, parse_ron_with, write_ron};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let options = ReadOptions {
        memory_budget: 64 << 20,
    };
    if let Ok(parsed) = parse_ron_with(&text, "fuzz.ron", &options) {
        let model = parsed.model;
        let written = write_ron(&model).expect("a read model writes");
        let back = parse_ron(&written, "back.ron")
            .expect("a written model reads back")
            .model;
        assert_eq!(
            (back.num_states(), back.num_actions(), back.num_observations()),
            (model.num_states(), model.num_actions(), model.num_observations())
        );
    }
});
