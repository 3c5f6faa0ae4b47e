//! Fuzz target for the Eliza script parser (`fba_control::actor::script`): any text parses or
//! fails with a line inside the text, and a script that parses answers any input without
//! panicking (the engine's matching is memoised, so no pattern blows up).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(s) = std::str::from_utf8(data) else {
        return;
    };
    // Split: the first part is the script, the rest a line said to it.
    let (script, said) = s.split_once('\u{0}').unwrap_or((s, "i remember my mother"));
    match fba_control::actor::Script::parse(script) {
        Err(e) => assert!(e.line <= script.lines().count().max(1), "{e}"),
        Ok(parsed) => {
            let mut e = fba_control::actor::eliza::Eliza::new(parsed, 1);
            let _ = e.initial();
            for _ in 0..3 {
                let _ = e.reply(said);
            }
        }
    }
});
