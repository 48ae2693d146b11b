//! The three policy readers (`.alpha`, SARSOP `.policy`, `.ron`): any text
//! is refused with an error, or read into a policy that writes back to the
//! same vectors.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pomdp_solvers::policy_file::{
    parse_alpha, parse_ron_policy, parse_sarsop_policy, write_alpha, write_ron_policy, write_sarsop_policy,
};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(p) = parse_alpha(&text, "fuzz.alpha") {
        let back = parse_alpha(&write_alpha(&p), "back.alpha").expect("a written .alpha reads back");
        assert_eq!(back.alphas, p.alphas);
    }
    if let Ok(p) = parse_sarsop_policy(&text, "fuzz.policy") {
        let back = parse_sarsop_policy(&write_sarsop_policy(&p), "back.policy").expect("a written .policy reads back");
        assert_eq!(back.alphas, p.alphas);
    }
    if let Ok(p) = parse_ron_policy(&text, "fuzz.ron") {
        let written = write_ron_policy(&p).expect("a read policy writes");
        let back = parse_ron_policy(&written, "back.ron").expect("a written .ron reads back");
        assert_eq!(back.alphas, p.alphas);
    }
});
