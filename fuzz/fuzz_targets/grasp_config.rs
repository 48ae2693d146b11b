//! The grasp configuration: any text is refused with an error, or read
//! into parameters that the check accepts or refuses without a panic; the
//! parameters it accepts write back to RON reading to the same parameters
//! (a NaN that the check refuses would not compare equal to itself).
#![no_main]

use libfuzzer_sys::fuzz_target;
use pomdp_gripper::GripperParams;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(params) = GripperParams::from_ron(&text, "fuzz.ron")
        && params.clone().check().is_ok()
    {
        let written = ron::to_string(&params).expect("parameters write");
        let back = GripperParams::from_ron(&written, "back.ron").expect("written parameters read back");
        assert_eq!(back, params);
    }
});
