//! The Eliza script: a line-oriented text file of keywords with ranks, decomposition patterns
//! and reassembly rules, read with errors that name the line.
//!
//! ```text
//! # a comment
//! initial: How do you do. What brings you here?
//! final: Goodbye. It was good talking to you.
//! quit: bye
//! pre: dont don't          # input words rewritten before matching
//! post: my your            # words of a captured part rewritten in the reply
//! synon: sad unhappy depressed
//! key: remember 5          # keyword and rank (default 0)
//!   act: thinking          # optional dialogue act of every reply of this key
//!   decomp: * i remember *       # `*` any words, `@sad` any word of that synonym group
//!     reasmb: Do you often think of (2)?   # (n): the n-th `*` or `@` part
//!     reasmb: goto what                    # continue with the rules of key `what`
//!   decomp: $ * my *             # `$`: the reply goes to memory, used when nothing matches
//!     reasmb: Earlier you spoke of your (2).
//! key: xnone                     # required: the replies when no keyword matches
//!   decomp: *
//!     reasmb: Please go on.
//! ```

use super::DialogueAct;
use std::collections::BTreeMap;

/// Largest script accepted, bytes.
pub const MAX_SCRIPT_BYTES: usize = 1 << 20;
/// Largest number of pattern elements in one decomposition.
pub const MAX_PATTERN: usize = 32;

/// What went wrong in a script, and on which line (1-based).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct ScriptError {
    /// 1-based line number (0 for the whole script).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

fn err(line: usize, message: impl Into<String>) -> ScriptError {
    ScriptError {
        line,
        message: message.into(),
    }
}

/// One element of a decomposition pattern.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Element {
    /// `*`: any number of words (a part).
    Any,
    /// `@name`: one word of a synonym group (a part).
    Synonym(String),
    /// A literal word.
    Word(String),
}

/// A reassembly rule.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Reassembly {
    /// Text with `(n)` references to parts.
    Text(String),
    /// Continue with another key's decompositions.
    Goto(String),
}

/// A decomposition pattern with its reassemblies.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Decomposition {
    /// The pattern.
    pub pattern: Vec<Element>,
    /// `$`: the reply is saved to memory instead of given.
    pub memory: bool,
    /// The reassemblies, used in turn.
    pub reassemblies: Vec<Reassembly>,
    /// Line of the `decomp:`.
    pub line: usize,
}

/// A keyword.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Key {
    /// The word.
    pub word: String,
    /// Rank: higher ranks are tried first.
    pub rank: i32,
    /// Dialogue act of its replies, when the script says.
    pub act: Option<DialogueAct>,
    /// Decompositions, tried in order.
    pub decomps: Vec<Decomposition>,
}

/// A parsed script.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Script {
    /// Opening lines.
    pub initial: Vec<String>,
    /// Closing lines.
    pub finals: Vec<String>,
    /// Words that end the conversation.
    pub quit: Vec<String>,
    /// Input substitutions.
    pub pre: BTreeMap<String, Vec<String>>,
    /// Part substitutions.
    pub post: BTreeMap<String, Vec<String>>,
    /// Synonym groups by name (the name is a member).
    pub synonyms: BTreeMap<String, Vec<String>>,
    /// Keys by word.
    pub keys: BTreeMap<String, Key>,
}

/// The script shipped with fba (`data/eliza.txt`).
pub const DEFAULT_SCRIPT: &str = include_str!("../../data/eliza.txt");

fn words(s: &str) -> Vec<String> {
    s.split_whitespace().map(|w| w.to_lowercase()).collect()
}

fn parts_in(pattern: &[Element]) -> usize {
    pattern
        .iter()
        .filter(|e| !matches!(e, Element::Word(_)))
        .count()
}

/// The `(n)` references of a reassembly text, or the line error for a malformed one.
fn references(text: &str, line: usize) -> Result<Vec<usize>, ScriptError> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find('(') {
        let after = &rest[i + 1..];
        let Some(j) = after.find(')') else {
            return Err(err(line, "unclosed '(' in reassembly"));
        };
        let inner = &after[..j];
        if !inner.is_empty() && inner.chars().all(|c| c.is_ascii_digit()) {
            let n: usize = inner
                .parse()
                .map_err(|_| err(line, format!("bad part number ({inner})")))?;
            out.push(n);
        }
        rest = &after[j + 1..];
    }
    Ok(out)
}

impl Script {
    /// Parses a script.
    pub fn parse(text: &str) -> Result<Script, ScriptError> {
        if text.len() > MAX_SCRIPT_BYTES {
            return Err(err(
                0,
                format!("script larger than {MAX_SCRIPT_BYTES} bytes"),
            ));
        }
        let mut s = Script::default();
        let mut key: Option<String> = None;
        let mut gotos: Vec<(usize, String)> = Vec::new();
        let mut last_line = 0;
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            last_line = line;
            let content = match raw.find('#') {
                Some(h) => &raw[..h],
                None => raw,
            }
            .trim();
            if content.is_empty() {
                continue;
            }
            let Some((tag, value)) = content.split_once(':') else {
                return Err(err(line, format!("expected 'tag: value', got {content:?}")));
            };
            let (tag, value) = (tag.trim().to_ascii_lowercase(), value.trim());
            let need = |v: &str| {
                if v.is_empty() {
                    Err(err(line, format!("'{tag}:' needs a value")))
                } else {
                    Ok(())
                }
            };
            match tag.as_str() {
                "initial" => {
                    need(value)?;
                    s.initial.push(value.to_string());
                }
                "final" => {
                    need(value)?;
                    s.finals.push(value.to_string());
                }
                "quit" => {
                    need(value)?;
                    s.quit.extend(words(value));
                }
                "pre" | "post" | "synon" => {
                    let w = words(value);
                    if w.len() < 2 {
                        return Err(err(
                            line,
                            format!("'{tag}:' needs a word and at least one more"),
                        ));
                    }
                    let map = match tag.as_str() {
                        "pre" => &mut s.pre,
                        "post" => &mut s.post,
                        _ => &mut s.synonyms,
                    };
                    if tag == "synon" {
                        map.insert(w[0].clone(), w.clone());
                    } else {
                        map.insert(w[0].clone(), w[1..].to_vec());
                    }
                }
                "key" => {
                    let w = words(value);
                    let (word, rank) = match w.as_slice() {
                        [word] => (word.clone(), 0),
                        [word, r] => (
                            word.clone(),
                            r.parse::<i32>().map_err(|_| {
                                err(line, format!("key rank {r:?} is not an integer"))
                            })?,
                        ),
                        _ => return Err(err(line, "'key:' takes a word and an optional rank")),
                    };
                    if s.keys.contains_key(&word) {
                        return Err(err(line, format!("key {word:?} defined twice")));
                    }
                    if let Some(prev) = key.as_ref().and_then(|k| s.keys.get(k)) {
                        check_key(prev, line)?;
                    }
                    s.keys.insert(
                        word.clone(),
                        Key {
                            word: word.clone(),
                            rank,
                            act: None,
                            decomps: Vec::new(),
                        },
                    );
                    key = Some(word);
                }
                "act" => {
                    let k = key
                        .as_ref()
                        .and_then(|k| s.keys.get_mut(k))
                        .ok_or_else(|| err(line, "'act:' outside a key"))?;
                    k.act = Some(
                        DialogueAct::from_name(value)
                            .ok_or_else(|| err(line, format!("unknown dialogue act {value:?}")))?,
                    );
                }
                "decomp" => {
                    let k = key
                        .as_ref()
                        .and_then(|k| s.keys.get_mut(k))
                        .ok_or_else(|| err(line, "'decomp:' outside a key"))?;
                    if let Some(d) = k.decomps.last() {
                        if d.reassemblies.is_empty() {
                            return Err(err(d.line, "decomposition without a reassembly"));
                        }
                    }
                    let mut w = words(value);
                    let memory = w.first().is_some_and(|x| x == "$");
                    if memory {
                        w.remove(0);
                    }
                    if w.is_empty() {
                        return Err(err(line, "empty decomposition pattern"));
                    }
                    if w.len() > MAX_PATTERN {
                        return Err(err(
                            line,
                            format!("pattern longer than {MAX_PATTERN} elements"),
                        ));
                    }
                    let pattern = w
                        .into_iter()
                        .map(|x| {
                            if x == "*" {
                                Element::Any
                            } else if let Some(name) = x.strip_prefix('@') {
                                Element::Synonym(name.to_string())
                            } else {
                                Element::Word(x)
                            }
                        })
                        .collect();
                    k.decomps.push(Decomposition {
                        pattern,
                        memory,
                        reassemblies: Vec::new(),
                        line,
                    });
                }
                "reasmb" => {
                    need(value)?;
                    let d = key
                        .as_ref()
                        .and_then(|k| s.keys.get_mut(k))
                        .and_then(|k| k.decomps.last_mut())
                        .ok_or_else(|| err(line, "'reasmb:' outside a decomposition"))?;
                    let r = match value.strip_prefix("goto ") {
                        Some(target) => {
                            let t = target.trim().to_lowercase();
                            gotos.push((line, t.clone()));
                            Reassembly::Goto(t)
                        }
                        None => {
                            let n = parts_in(&d.pattern);
                            for r in references(value, line)? {
                                if r == 0 || r > n {
                                    return Err(err(
                                        line,
                                        format!("part ({r}) but the pattern has {n} parts"),
                                    ));
                                }
                            }
                            Reassembly::Text(value.to_string())
                        }
                    };
                    d.reassemblies.push(r);
                }
                other => return Err(err(line, format!("unknown tag {other:?}"))),
            }
        }
        if let Some(prev) = key.as_ref().and_then(|k| s.keys.get(k)) {
            check_key(prev, last_line)?;
        }
        for (line, t) in gotos {
            if !s.keys.contains_key(&t) {
                return Err(err(line, format!("goto unknown key {t:?}")));
            }
        }
        for k in s.keys.values() {
            for d in &k.decomps {
                for e in &d.pattern {
                    if let Element::Synonym(n) = e {
                        if !s.synonyms.contains_key(n) {
                            return Err(err(d.line, format!("@{n}: no 'synon: {n} …' line")));
                        }
                    }
                }
            }
        }
        if !s.keys.contains_key("xnone") {
            return Err(err(
                last_line,
                "no 'key: xnone' (the replies when nothing matches)",
            ));
        }
        Ok(s)
    }
}

fn check_key(k: &Key, line: usize) -> Result<(), ScriptError> {
    match k.decomps.last() {
        None => Err(err(line, format!("key {:?} has no decomposition", k.word))),
        Some(d) if d.reassemblies.is_empty() => {
            Err(err(d.line, "decomposition without a reassembly"))
        }
        _ => Ok(()),
    }
}
