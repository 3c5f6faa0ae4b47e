//! The autonomous actor: the Eliza engine (decomposition, reassembly, memory, replay for a
//! seed), the script parser's errors, dialogue acts and the gestures they call for, idle
//! behaviour and bounded joint rates.

use fba_control::actor::eliza::Eliza;
use fba_control::actor::gesture::Gesture;
use fba_control::actor::script::{DEFAULT_SCRIPT, Script};
use fba_control::actor::{Actor, DialogueAct, classify};
use fba_control::skills::blend::{DEFAULT_MAX_RATE, max_bap_rate};
use fba_control::skills::{Posture, Skill, frames_of};
use fba_core::{BapFrame, BapId};

const FPS: f64 = 25.0;

const TALK: [&str; 8] = [
    "Hello",
    "I remember my first bicycle",
    "My mother was strict",
    "I am sad today",
    "Perhaps it is the weather",
    "The weather is grey",
    "You are a computer",
    "no",
];

/// Replies and frames of a whole conversation.
fn converse(seed: u64) -> (Vec<String>, Vec<BapFrame>) {
    let mut a = Actor::with_default_script(seed).unwrap();
    let mut texts = vec![a.greet().text];
    let mut ps: Vec<Posture> = vec![a.step(0.0)];
    for line in TALK {
        let r = a.hear(line);
        texts.push(r.text);
        for _ in 0..((r.duration + 1.0) * FPS) as usize {
            ps.push(a.step(1.0 / FPS));
        }
    }
    (texts, frames_of(&ps))
}

#[test]
fn a_conversation_replays_identically_for_a_seed() {
    let (t1, f1) = converse(11);
    let (t2, f2) = converse(11);
    assert_eq!(t1, t2);
    assert_eq!(f1, f2);
    let others: Vec<_> = (12..16).map(|s| converse(s).0).collect();
    assert!(others.iter().any(|t| *t != t1), "every seed says the same");
}

fn eliza() -> Eliza {
    Eliza::new(Script::parse(DEFAULT_SCRIPT).unwrap(), 3)
}

#[test]
fn decomposition_and_reassembly() {
    let mut e = eliza();
    let r = e.reply("I remember my first bicycle.");
    assert_eq!(r.key, "remember");
    assert!(r.text.contains("your first bicycle"), "{}", r.text);
    let r = e.reply("i am unhappy at work");
    assert_eq!(r.key, "i");
    assert!(r.text.contains("unhappy"), "{}", r.text);
    // The highest-ranked keyword wins over an earlier one.
    let r = e.reply("you know, I remember the sea");
    assert_eq!(r.key, "remember", "{}", r.text);
    // A pattern, piece by piece: `*` parts and `@` synonyms are numbered.
    let script = e.script().clone();
    let key = &script.keys["i"];
    let d = key
        .decomps
        .iter()
        .find(|d| d.pattern.len() == 5)
        .expect("* i am @sad *");
    let words: Vec<String> = "well i am depressed lately"
        .split(' ')
        .map(String::from)
        .collect();
    let parts = e.decompose(&d.pattern, &words).unwrap();
    assert_eq!(
        parts,
        [
            vec!["well".to_string()],
            vec!["depressed".into()],
            vec!["lately".into()]
        ]
    );
    assert_eq!(
        e.reassemble("Why (2), (3)?", &parts),
        "Why depressed, lately?"
    );
    // `goto` follows another key's rules.
    let r = e.reply("why is that");
    assert!(
        [
            "Why do you ask?",
            "What answer would please you most?",
            "What do you think?"
        ]
        .contains(&r.text.as_str()),
        "{}",
        r.text
    );
}

#[test]
fn memory_answers_when_nothing_matches() {
    let mut e = eliza();
    let first = e.reply("My job is boring");
    assert_eq!(first.key, "my");
    assert_eq!(e.memory().count(), 1);
    let later = e.reply("the weather is grey");
    assert_eq!(later.key, "memory");
    assert!(later.text.contains("your job is boring"), "{}", later.text);
    assert_eq!(e.memory().count(), 0);
    let none = e.reply("the weather is grey");
    assert_eq!(none.key, "xnone");
}

#[test]
fn quitting_says_goodbye_and_waves() {
    let mut a = Actor::with_default_script(1).unwrap();
    let r = a.hear("ok bye now");
    assert!(r.finished);
    assert!(r.acts.contains(&DialogueAct::Farewell));
    assert!(r.gestures.iter().any(|g| g.gesture == Gesture::Wave));
}

#[test]
fn dialogue_acts_map_to_gestures() {
    let acts = |t: &str| {
        classify(t, None, false)
            .into_iter()
            .map(|a| a.0)
            .collect::<Vec<_>>()
    };
    assert!(acts("Hello to you too.").contains(&DialogueAct::Greeting));
    assert!(acts("Yes, I see. Tell me more.").contains(&DialogueAct::Agreement));
    assert!(acts("No? Why not?").contains(&DialogueAct::Negation));
    assert!(acts("No? Why not?").contains(&DialogueAct::Question));
    assert!(acts("Perhaps. Why the doubt?").contains(&DialogueAct::Uncertainty));
    assert!(acts("Hmm, let me think.").contains(&DialogueAct::Thinking));
    assert!(acts("You are not really talking about me.").contains(&DialogueAct::Reference));
    assert_eq!(acts("The sea is wide."), [DialogueAct::Statement]);
    for (a, g) in [
        (DialogueAct::Greeting, Some(Gesture::Wave)),
        (DialogueAct::Farewell, Some(Gesture::Wave)),
        (DialogueAct::Agreement, Some(Gesture::Nod)),
        (DialogueAct::Negation, Some(Gesture::HeadShake)),
        (DialogueAct::Uncertainty, Some(Gesture::Shrug)),
        (DialogueAct::Thinking, Some(Gesture::Think)),
        (DialogueAct::Reference, Some(Gesture::Point)),
        (DialogueAct::Question, Some(Gesture::Tilt)),
        (DialogueAct::Statement, None),
    ] {
        assert_eq!(a.gesture(), g, "{a:?}");
        assert_eq!(DialogueAct::from_name(a.name()), Some(a));
    }
    // Timed to the words: the shake of "I said no" comes after the nod of "Yes".
    let c = classify("Yes, but then I said no.", None, false);
    let (yes, no) = (c[0], c[1]);
    assert_eq!(
        (yes.0, no.0),
        (DialogueAct::Agreement, DialogueAct::Negation)
    );
    assert!(no.1 > yes.1);
}

/// Peak-to-peak of `bap` over frames `from..to`.
fn swing(frames: &[BapFrame], bap: &str, from: usize, to: usize) -> i32 {
    let b = BapId::from_name(bap).unwrap();
    let v: Vec<i32> = frames[from..to.min(frames.len())]
        .iter()
        .map(|f| f.value_or_default(b))
        .collect();
    v.iter().max().unwrap() - v.iter().min().unwrap()
}

#[test]
fn the_body_performs_the_gestures_of_a_reply() {
    // (input, gesture expected, a BAP the gesture moves, at least this much, 1e-5 rad)
    let cases = [
        ("hello", Gesture::Wave, "r_shoulder_abduct", 50_000),
        ("no", Gesture::HeadShake, "skullbase_torsion", 30_000),
        ("yes", Gesture::Nod, "skullbase_tilt", 20_000),
        (
            "perhaps so",
            Gesture::Shrug,
            "l_sternoclavicular_abduct",
            15_000,
        ),
        (
            "I dreamed about the sea",
            Gesture::Think,
            "r_elbow_flexion",
            100_000,
        ),
        ("you are strange", Gesture::Point, "r_index2_flexion", 0),
    ];
    for (input, gesture, bap, least) in cases {
        let mut a = Actor::with_default_script(4).unwrap();
        let mut ps = vec![a.step(0.0)];
        for _ in 0..25 {
            ps.push(a.step(1.0 / FPS));
        }
        let r = a.hear(input);
        let g = r
            .gestures
            .iter()
            .find(|g| g.gesture == gesture)
            .unwrap_or_else(|| {
                panic!(
                    "{input:?} -> {:?}: no {gesture:?} in {:?}",
                    r.text, r.gestures
                )
            });
        let start = ps.len();
        for _ in 0..((r.duration + 0.5) * FPS) as usize {
            ps.push(a.step(1.0 / FPS));
        }
        let frames = frames_of(&ps);
        let (from, to) = (
            start + (g.onset * FPS) as usize,
            start + ((g.onset + g.duration) * FPS) as usize + 1,
        );
        let moved = swing(&frames, bap, from, to);
        let before = swing(&frames, bap, 0, start);
        assert!(
            moved > least && moved > 3 * before.max(1),
            "{input:?}: {bap} moved {moved} (idle {before})"
        );
        assert!(max_bap_rate(&frames, FPS) <= DEFAULT_MAX_RATE * 1.001);
    }
}

#[test]
fn idle_behaviour_between_turns() {
    let mut a = Actor::with_default_script(2).unwrap();
    let ps: Vec<Posture> = (0..(20.0 * FPS) as usize)
        .map(|i| a.step(if i == 0 { 0.0 } else { 1.0 / FPS }))
        .collect();
    let frames = frames_of(&ps);
    let n = frames.len();
    // Breathing (clavicles), weight shifts (the pelvis sideways), glances (the head turns).
    assert!(swing(&frames, "l_sternoclavicular_abduct", 0, n) > 1000);
    assert!(swing(&frames, "HumanoidRoot_tr_lateral", 0, n) > 5);
    assert!(swing(&frames, "skullbase_torsion", 0, n) > 2000);
    assert!(max_bap_rate(&frames, FPS) <= DEFAULT_MAX_RATE * 1.001);
}

#[test]
fn script_errors_name_the_line() {
    let ok = "key: xnone\n  decomp: *\n    reasmb: Go on.\n";
    assert!(Script::parse(ok).is_ok());
    let cases: [(&str, usize, &str); 10] = [
        ("bogus line\n", 1, "expected 'tag: value'"),
        ("# c\nwhat: x\n", 2, "unknown tag"),
        ("decomp: *\n", 1, "outside a key"),
        ("key: a\nreasmb: x\n", 2, "outside a decomposition"),
        ("key: a 1.5\n", 1, "not an integer"),
        (
            "key: a\n  decomp: * x\n    reasmb: (2)\n",
            3,
            "pattern has 1 parts",
        ),
        (
            "key: a\n  decomp: *\n    reasmb: goto nowhere\nkey: xnone\n  decomp: *\n    reasmb: .\n",
            3,
            "goto unknown key",
        ),
        (
            "key: a\n  decomp: @feel *\n    reasmb: x\nkey: xnone\n  decomp: *\n    reasmb: .\n",
            2,
            "no 'synon: feel",
        ),
        (
            "key: a\n  decomp: *\n  decomp: *\n    reasmb: x\n",
            2,
            "without a reassembly",
        ),
        ("key: a\n  decomp: *\n    reasmb: x\n", 3, "no 'key: xnone'"),
    ];
    for (text, line, what) in cases {
        let e = Script::parse(text).unwrap_err();
        assert_eq!(e.line, line, "{text:?}: {e}");
        assert!(e.to_string().starts_with(&format!("line {line}: ")), "{e}");
        assert!(e.message.contains(what), "{text:?}: {e}");
    }
    let act = Script::parse("key: a\n  act: dancing\n").unwrap_err();
    assert_eq!(
        (act.line, act.message.contains("unknown dialogue act")),
        (2, true)
    );
}

#[test]
fn odd_input_never_panics() {
    let mut e = eliza();
    let long = "word ".repeat(5000);
    for input in [
        "",
        "   ",
        "?!.,;",
        "(1) (2) (99)",
        "ÄÖÜ ß 日本語",
        long.as_str(),
        "i i i i i i i i i i i i",
    ] {
        let r = e.reply(input);
        assert!(!r.text.is_empty(), "{input:?}");
    }
}

/// `Actor::converse`: the frames asked for, numbered from 0 and carrying the mask; still before
/// the greeting at one second, moving after it (the greeting waves).
#[test]
fn a_scripted_conversation_greets_after_one_second() {
    let mask = fba_core::demo::DemoBody::Full.mask();
    let mut actor = Actor::with_default_script(1).unwrap();
    let frames = actor.converse(&["Hello", "bye"], 100, 25.0, &mask, 2.0);
    assert_eq!(frames.len(), 100);
    assert!(
        frames
            .iter()
            .enumerate()
            .all(|(i, f)| f.number == i as u32 && *f.mask() == mask)
    );
    let shoulder = BapId::from_name("r_shoulder_abduct").unwrap();
    let spread = |r: std::ops::Range<usize>| {
        let v: Vec<i32> = frames[r]
            .iter()
            .map(|f| f.value_or_default(shoulder))
            .collect();
        v.iter().max().unwrap() - v.iter().min().unwrap()
    };
    assert!(
        spread(30..100) > 4 * spread(0..25).max(100),
        "{} vs {}",
        spread(30..100),
        spread(0..25)
    );
}
