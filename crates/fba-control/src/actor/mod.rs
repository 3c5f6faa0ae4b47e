//! The autonomous actor (Capin & Thalmann §3): an Eliza-style conversational engine with a
//! body. The user types; the actor answers in text, and its body answers in BAPs — gestures
//! chosen by the dialogue acts of the reply and timed to its words, the gaze on the user while
//! it speaks, and idle behaviour (breathing, weight shifts, glances) between turns.
//!
//! * [`script`]: the script format (`data/eliza.txt`, embedded), read with line-numbered errors.
//! * [`eliza`]: the engine (keywords with ranks, decomposition and reassembly, memory), seeded.
//! * [`gesture`]: the gestures and the gaze as posture layers.
//!
//! ```
//! use fba_control::actor::{Actor, DialogueAct};
//! use fba_control::skills::Skill;
//!
//! let mut a = Actor::with_default_script(7).unwrap();
//! let r = a.hear("Hello there");
//! assert!(r.acts.contains(&DialogueAct::Greeting));
//! let first = a.step(0.0);
//! let later = a.step(0.5);
//! assert_ne!(first, later); // the body moves with the reply
//! ```

pub mod eliza;
pub mod gesture;
pub mod script;

use crate::skills::blend::{DEFAULT_MAX_RATE, DEFAULT_MAX_SPEED, RateLimiter};
use crate::skills::breathe::{Breathe, BreatheParams};
use crate::skills::pick::stance_posture;
use crate::skills::{Posture, Rng, Skill};
use eliza::Eliza;
use fba_body::skeleton::Skeleton;
use gesture::{Gesture, USER, gaze_posture, gesture_posture, look_at};
pub use script::{Script, ScriptError};

/// Words per second of the actor's (imagined) speech: replies last as long as saying them.
pub const SPEECH_RATE: f64 = 2.6;

/// What a reply does in the conversation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DialogueAct {
    /// Opening: hello.
    Greeting,
    /// Closing: goodbye.
    Farewell,
    /// Asking.
    Question,
    /// Yes, I see.
    Agreement,
    /// No, not.
    Negation,
    /// Perhaps, not sure.
    Uncertainty,
    /// Let me think.
    Thinking,
    /// About you, the listener.
    Reference,
    /// Anything else.
    Statement,
}

impl DialogueAct {
    /// Every act.
    pub const ALL: [DialogueAct; 9] = [
        DialogueAct::Greeting,
        DialogueAct::Farewell,
        DialogueAct::Question,
        DialogueAct::Agreement,
        DialogueAct::Negation,
        DialogueAct::Uncertainty,
        DialogueAct::Thinking,
        DialogueAct::Reference,
        DialogueAct::Statement,
    ];

    /// The name used in scripts.
    pub fn name(self) -> &'static str {
        match self {
            DialogueAct::Greeting => "greeting",
            DialogueAct::Farewell => "farewell",
            DialogueAct::Question => "question",
            DialogueAct::Agreement => "agreement",
            DialogueAct::Negation => "negation",
            DialogueAct::Uncertainty => "uncertainty",
            DialogueAct::Thinking => "thinking",
            DialogueAct::Reference => "reference",
            DialogueAct::Statement => "statement",
        }
    }

    /// The act named `name` (as in scripts).
    pub fn from_name(name: &str) -> Option<DialogueAct> {
        let n = name.trim().to_ascii_lowercase();
        DialogueAct::ALL.into_iter().find(|a| a.name() == n)
    }

    /// The gesture the act calls for (`None`: the gaze alone).
    pub fn gesture(self) -> Option<Gesture> {
        match self {
            DialogueAct::Greeting | DialogueAct::Farewell => Some(Gesture::Wave),
            DialogueAct::Question => Some(Gesture::Tilt),
            DialogueAct::Agreement => Some(Gesture::Nod),
            DialogueAct::Negation => Some(Gesture::HeadShake),
            DialogueAct::Uncertainty => Some(Gesture::Shrug),
            DialogueAct::Thinking => Some(Gesture::Think),
            DialogueAct::Reference => Some(Gesture::Point),
            DialogueAct::Statement => None,
        }
    }
}

/// The acts of a reply, each with the index of the word that carries it.
pub fn classify(
    text: &str,
    tagged: Option<DialogueAct>,
    finished: bool,
) -> Vec<(DialogueAct, usize)> {
    let words: Vec<String> = text
        .split(|c: char| !(c.is_alphanumeric() || c == '\''))
        .filter(|w| !w.is_empty())
        .map(|w| w.to_lowercase())
        .collect();
    let mut acts: Vec<(DialogueAct, usize)> = Vec::new();
    let mut add = |a: DialogueAct, i: usize| {
        if !acts.iter().any(|(b, _)| *b == a) {
            acts.push((a, i));
        }
    };
    if finished {
        add(DialogueAct::Farewell, 0);
    }
    if let Some(a) = tagged {
        add(a, 0);
    }
    for (i, w) in words.iter().enumerate() {
        let prev = if i > 0 { words[i - 1].as_str() } else { "" };
        match w.as_str() {
            "hello" | "hi" | "greetings" => add(DialogueAct::Greeting, i),
            "goodbye" | "farewell" | "bye" => add(DialogueAct::Farewell, i),
            "yes" | "understand" | "certainly" | "agree" => add(DialogueAct::Agreement, i),
            "see" if prev == "i" => add(DialogueAct::Agreement, i),
            "sure" if prev == "not" => add(DialogueAct::Uncertainty, i),
            "perhaps" | "maybe" | "possibly" | "doubt" | "might" => {
                add(DialogueAct::Uncertainty, i)
            }
            "no" | "not" | "never" | "don't" | "can't" | "nothing" => add(DialogueAct::Negation, i),
            "hmm" | "think" | "consider" | "wonder" => add(DialogueAct::Thinking, i),
            "you" | "yourself" if i == 0 => add(DialogueAct::Reference, i),
            _ => {}
        }
    }
    if text.trim_end().ends_with('?') {
        add(DialogueAct::Question, words.len().saturating_sub(1));
    }
    if acts.is_empty() {
        acts.push((DialogueAct::Statement, 0));
    }
    acts.sort_by_key(|a| a.1);
    acts
}

/// A gesture placed in time, seconds from the start of the reply.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimedGesture {
    /// The gesture.
    pub gesture: Gesture,
    /// Start, s after the reply starts.
    pub onset: f64,
    /// Length, s.
    pub duration: f64,
}

/// The actor's answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Reply {
    /// What it says.
    pub text: String,
    /// The keyword that answered.
    pub key: String,
    /// Its dialogue acts, in the order of their words.
    pub acts: Vec<DialogueAct>,
    /// The gestures, timed to the words.
    pub gestures: Vec<TimedGesture>,
    /// Seconds the reply takes (speech and gestures).
    pub duration: f64,
    /// True when the conversation is over.
    pub finished: bool,
}

/// The actor: conversation, body and idle behaviour (a [`Skill`]).
pub struct Actor {
    eliza: Eliza,
    skel: Skeleton,
    rng: Rng,
    breathe: Breathe,
    limiter: RateLimiter,
    t: f64,
    /// Gestures of the current reply, in absolute time.
    active: Vec<(Gesture, f64, f64)>,
    speaking_until: f64,
    gaze: (f64, f64),
    gaze_target: (f64, f64),
    next_glance: f64,
    shift: f64,
    shift_target: f64,
    next_shift: f64,
}

impl Actor {
    /// An actor on `script`, seeded, with the default body.
    pub fn new(script: Script, seed: u64) -> Actor {
        let skel = Skeleton::hanim();
        let user = look_at(&skel, USER);
        Actor {
            eliza: Eliza::new(script, seed),
            skel,
            rng: Rng::new(seed.wrapping_add(1)),
            breathe: Breathe::clamped(BreatheParams {
                rate: 13.0,
                depth: 0.6,
                seed,
            }),
            limiter: RateLimiter::new(DEFAULT_MAX_RATE, DEFAULT_MAX_SPEED),
            t: 0.0,
            active: Vec::new(),
            speaking_until: 0.0,
            gaze: user,
            gaze_target: user,
            next_glance: 2.0,
            shift: 0.0,
            shift_target: 0.0,
            next_shift: 3.0,
        }
    }

    /// An actor on the script shipped with fba.
    pub fn with_default_script(seed: u64) -> Result<Actor, ScriptError> {
        Ok(Actor::new(Script::parse(script::DEFAULT_SCRIPT)?, seed))
    }

    /// The engine (script, memory).
    pub fn eliza(&self) -> &Eliza {
        &self.eliza
    }

    /// The opening line, with its gestures, starting now.
    pub fn greet(&mut self) -> Reply {
        let text = self.eliza.initial();
        self.perform(text, "initial".into(), Some(DialogueAct::Greeting), false)
    }

    /// The answer to `input`, with its gestures, starting now.
    pub fn hear(&mut self, input: &str) -> Reply {
        let r = self.eliza.reply(input);
        let tagged = self.eliza.script().keys.get(&r.key).and_then(|k| k.act);
        self.perform(r.text, r.key, tagged, r.finished)
    }

    fn perform(
        &mut self,
        text: String,
        key: String,
        tagged: Option<DialogueAct>,
        finished: bool,
    ) -> Reply {
        let acts = classify(&text, tagged, finished);
        let n_words = text.split_whitespace().count() as f64;
        let mut busy = [0f64; 2];
        let mut gestures = Vec::new();
        for &(act, word) in &acts {
            let Some(g) = act.gesture() else { continue };
            let wanted = if g == Gesture::Think {
                0.0
            } else {
                0.15 + word as f64 / SPEECH_RATE
            };
            let onset = wanted.max(busy[g.channel()]);
            busy[g.channel()] = onset + g.duration();
            gestures.push(TimedGesture {
                gesture: g,
                onset,
                duration: g.duration(),
            });
        }
        let speech = 0.4 + n_words / SPEECH_RATE;
        let duration = gestures
            .iter()
            .map(|g| g.onset + g.duration)
            .fold(speech, f64::max);
        self.active = gestures
            .iter()
            .map(|g| (g.gesture, self.t + g.onset, g.duration))
            .collect();
        self.speaking_until = self.t + duration;
        Reply {
            text,
            key,
            acts: acts.into_iter().map(|a| a.0).collect(),
            gestures,
            duration,
            finished,
        }
    }

    /// True while the actor is still answering.
    pub fn speaking(&self) -> bool {
        self.t < self.speaking_until
    }

    /// `frames` frames of a scripted conversation at `fps`, as a user would hold it: the
    /// greeting after one second, then each of `lines` in turn (round again when they run out),
    /// each typed `pause_s` after the last reply ended; the actor idles in between. Frames carry
    /// `mask`, numbered from 0.
    pub fn converse(
        &mut self,
        lines: &[&str],
        frames: u32,
        fps: f64,
        mask: &fba_core::BapMask,
        pause_s: f64,
    ) -> Vec<fba_core::BapFrame> {
        let (mut t, mut next, mut line) = (0.0f64, 1.0f64, 0usize);
        (0..frames)
            .map(|i| {
                let dt = if i == 0 { 0.0 } else { 1.0 / fps };
                t += dt;
                if !self.speaking() && t >= next {
                    let r = if line == 0 || lines.is_empty() {
                        self.greet()
                    } else {
                        self.hear(lines[(line - 1) % lines.len()])
                    };
                    line += 1;
                    next = t + r.duration + pause_s;
                }
                Skill::step(self, dt).to_frame(i, mask)
            })
            .collect()
    }

    fn idle(&mut self, dt: f64) -> Posture {
        let user = look_at(&self.skel, USER);
        if self.speaking() {
            self.gaze_target = user;
        } else if self.t >= self.next_glance {
            self.gaze_target = if self.rng.unit() < 0.5 {
                user
            } else {
                (
                    user.0 + self.rng.range(-0.45, 0.45),
                    user.1 + self.rng.range(-0.12, 0.15),
                )
            };
            self.next_glance = self.t + self.rng.range(1.5, 4.5);
        }
        if self.t >= self.next_shift {
            self.shift_target = self.rng.range(-0.03, 0.03);
            self.next_shift = self.t + self.rng.range(4.0, 8.0);
        }
        let k = 1.0 - (-5.0 * dt).exp();
        self.gaze.0 += (self.gaze_target.0 - self.gaze.0) * k;
        self.gaze.1 += (self.gaze_target.1 - self.gaze.1) * k;
        let ks = 1.0 - (-0.8 * dt).exp();
        self.shift += (self.shift_target - self.shift) * ks;
        let mut p = stance_posture(&self.skel, glam::DVec3::new(self.shift, -0.004, 0.0), 0.0);
        p.set_rot(crate::skills::bap(3), -0.6 * self.shift);
        p.layer(&self.breathe.step(dt));
        p.layer(&gaze_posture(self.gaze.0, self.gaze.1));
        p
    }
}

impl Skill for Actor {
    fn step(&mut self, dt: f64) -> Posture {
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        self.t += dt;
        let mut p = self.idle(dt);
        for &(g, start, d) in &self.active {
            let tau = (self.t - start) / d;
            if (0.0..=1.0).contains(&tau) {
                p.layer(&gesture_posture(&self.skel, g, tau));
            }
        }
        self.active.retain(|&(_, s, d)| self.t <= s + d);
        self.limiter.apply(&p, dt)
    }
}
