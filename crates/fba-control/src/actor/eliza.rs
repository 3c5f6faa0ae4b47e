//! The Eliza engine (after Weizenbaum 1966): the input is split into clauses, its words
//! rewritten (`pre:`), its keywords ranked; the first decomposition of the best keyword that
//! matches takes the input apart, and a reassembly of that decomposition — used in turn, from a
//! seeded starting point — puts a reply together from the parts, rewritten (`post:`).
//! Decompositions marked `$` save their reply to a memory that answers when no keyword does.
//! Everything is deterministic for a seed, so a conversation replays identically.

use super::script::{Element, Reassembly, Script};
use crate::skills::Rng;
use std::collections::{BTreeMap, VecDeque};

/// Longest input considered, characters; the rest is ignored.
pub const MAX_INPUT_CHARS: usize = 2000;
/// Most words considered in one input.
pub const MAX_WORDS: usize = 200;
/// Memory capacity (oldest forgotten first).
pub const MEMORY: usize = 16;
/// Longest chain of `goto`s followed.
const MAX_GOTOS: usize = 8;

/// A reply of the engine.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ElizaReply {
    /// The text.
    pub text: String,
    /// The keyword whose rule answered (`xnone` when none, `memory` for a remembered reply,
    /// `quit` for the closing line).
    pub key: String,
    /// True when the reply closes the conversation.
    pub finished: bool,
}

/// The engine: a script, a seed, and the conversation's memory.
#[derive(Clone, Debug)]
pub struct Eliza {
    script: Script,
    rng: Rng,
    /// Next reassembly per (key, decomposition index).
    cursor: BTreeMap<(String, usize), usize>,
    memory: VecDeque<String>,
}

/// Lower-case words with clause breaks at `. , ; ! ?`.
fn clauses(input: &str) -> Vec<Vec<String>> {
    let text: String = input.chars().take(MAX_INPUT_CHARS).collect();
    let mut out = Vec::new();
    let mut n = 0;
    for clause in text.split(['.', ',', ';', '!', '?']) {
        let words: Vec<String> = clause
            .split(|c: char| !(c.is_alphanumeric() || c == '\''))
            .filter(|w| !w.is_empty())
            .map(|w| w.to_lowercase())
            .take(MAX_WORDS.saturating_sub(n))
            .collect();
        n += words.len();
        if !words.is_empty() {
            out.push(words);
        }
    }
    out
}

fn substitute(words: &[String], map: &BTreeMap<String, Vec<String>>) -> Vec<String> {
    words
        .iter()
        .flat_map(|w| map.get(w).cloned().unwrap_or_else(|| vec![w.clone()]))
        .collect()
}

impl Eliza {
    /// An engine on `script`, seeded.
    pub fn new(script: Script, seed: u64) -> Eliza {
        Eliza {
            script,
            rng: Rng::new(seed),
            cursor: BTreeMap::new(),
            memory: VecDeque::new(),
        }
    }

    /// The script.
    pub fn script(&self) -> &Script {
        &self.script
    }

    /// What is in memory, oldest first.
    pub fn memory(&self) -> impl Iterator<Item = &str> {
        self.memory.iter().map(String::as_str)
    }

    /// An opening line.
    pub fn initial(&mut self) -> String {
        let n = self.script.initial.len();
        let i = self.rng.below(n);
        self.script
            .initial
            .get(i)
            .cloned()
            .unwrap_or_else(|| "Hello.".into())
    }

    /// Matches `pattern` against `words`; the parts (`*` and `@`) on success.
    pub fn decompose(&self, pattern: &[Element], words: &[String]) -> Option<Vec<Vec<String>>> {
        let mut failed = vec![false; (pattern.len() + 1) * (words.len() + 1)];
        let mut parts = Vec::new();
        if self.matches(pattern, words, 0, 0, &mut failed, &mut parts) {
            Some(parts)
        } else {
            None
        }
    }

    fn matches(
        &self,
        pattern: &[Element],
        words: &[String],
        pi: usize,
        wi: usize,
        failed: &mut [bool],
        parts: &mut Vec<Vec<String>>,
    ) -> bool {
        let slot = pi * (words.len() + 1) + wi;
        if failed[slot] {
            return false;
        }
        let ok = match pattern.get(pi) {
            None => wi == words.len(),
            Some(Element::Word(w)) => {
                words.get(wi) == Some(w)
                    && self.matches(pattern, words, pi + 1, wi + 1, failed, parts)
            }
            Some(Element::Synonym(name)) => match (words.get(wi), self.script.synonyms.get(name)) {
                (Some(w), Some(group)) if group.contains(w) => {
                    parts.push(vec![w.clone()]);
                    let ok = self.matches(pattern, words, pi + 1, wi + 1, failed, parts);
                    if !ok {
                        parts.pop();
                    }
                    ok
                }
                _ => false,
            },
            Some(Element::Any) => {
                let mut found = false;
                for end in wi..=words.len() {
                    parts.push(words[wi..end].to_vec());
                    if self.matches(pattern, words, pi + 1, end, failed, parts) {
                        found = true;
                        break;
                    }
                    parts.pop();
                }
                found
            }
        };
        if !ok {
            failed[slot] = true;
        }
        ok
    }

    /// Fills a reassembly text with parts, each rewritten by `post:`.
    pub fn reassemble(&self, text: &str, parts: &[Vec<String>]) -> String {
        let mut out = String::new();
        let mut rest = text;
        while let Some(i) = rest.find('(') {
            out.push_str(&rest[..i]);
            let after = &rest[i + 1..];
            match after.find(')') {
                Some(j) if after[..j].chars().all(|c| c.is_ascii_digit()) && j > 0 => {
                    let n: usize = after[..j].parse().unwrap_or(0);
                    if let Some(p) = n.checked_sub(1).and_then(|k| parts.get(k)) {
                        out.push_str(&substitute(p, &self.script.post).join(" "));
                    }
                    rest = &after[j + 1..];
                }
                _ => {
                    out.push('(');
                    rest = after;
                }
            }
        }
        out.push_str(rest);
        capitalise(&out)
    }

    fn next_reassembly(&mut self, key: &str, d: usize, n: usize) -> usize {
        let seed = self.rng.below(n);
        let c = self.cursor.entry((key.to_string(), d)).or_insert(seed);
        let i = *c % n.max(1);
        *c = (i + 1) % n.max(1);
        i
    }

    /// Tries the rules of `key` on `words`: a reply, after any `goto`s; memory replies are saved.
    fn try_key(&mut self, key: &str, words: &[String], depth: usize) -> Option<String> {
        if depth > MAX_GOTOS {
            return None;
        }
        let decomps = self.script.keys.get(key)?.decomps.clone();
        for (di, d) in decomps.iter().enumerate() {
            let Some(parts) = self.decompose(&d.pattern, words) else {
                continue;
            };
            if d.reassemblies.is_empty() {
                continue;
            }
            let ri = self.next_reassembly(key, di, d.reassemblies.len());
            match &d.reassemblies[ri] {
                Reassembly::Goto(k) => {
                    let k = k.clone();
                    if let Some(r) = self.try_key(&k, words, depth + 1) {
                        return Some(r);
                    }
                }
                Reassembly::Text(t) => {
                    let reply = self.reassemble(t, &parts);
                    if d.memory {
                        if self.memory.len() == MEMORY {
                            self.memory.pop_front();
                        }
                        self.memory.push_back(reply);
                        continue;
                    }
                    return Some(reply);
                }
            }
        }
        None
    }

    /// The reply to `input`.
    pub fn reply(&mut self, input: &str) -> ElizaReply {
        let cl = clauses(input);
        let all: Vec<&String> = cl.iter().flatten().collect();
        if all.iter().any(|w| self.script.quit.contains(w)) {
            let n = self.script.finals.len();
            let i = self.rng.below(n);
            return ElizaReply {
                text: self
                    .script
                    .finals
                    .get(i)
                    .cloned()
                    .unwrap_or_else(|| "Goodbye.".into()),
                key: "quit".into(),
                finished: true,
            };
        }
        // The clause holding the highest-ranked keyword; its keywords by rank, then position.
        let mut best: Option<(i32, Vec<String>, Vec<String>)> = None;
        for c in &cl {
            let words = substitute(c, &self.script.pre);
            let mut keys: Vec<(i32, usize, String)> = words
                .iter()
                .enumerate()
                .filter_map(|(i, w)| self.script.keys.get(w).map(|k| (k.rank, i, k.word.clone())))
                .filter(|(_, _, w)| w != "xnone")
                .collect();
            keys.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
            keys.dedup_by(|a, b| a.2 == b.2);
            if let Some(top) = keys.first().map(|k| k.0) {
                if best.as_ref().is_none_or(|b| top > b.0) {
                    best = Some((top, words, keys.into_iter().map(|k| k.2).collect()));
                }
            }
        }
        if let Some((_, words, keys)) = best {
            for k in keys {
                if let Some(text) = self.try_key(&k, &words, 0) {
                    return ElizaReply {
                        text,
                        key: k,
                        finished: false,
                    };
                }
            }
        }
        if let Some(m) = self.memory.pop_front() {
            return ElizaReply {
                text: m,
                key: "memory".into(),
                finished: false,
            };
        }
        let words = cl.first().cloned().unwrap_or_default();
        let text = self
            .try_key("xnone", &words, 0)
            .or_else(|| self.try_key("xnone", &[], 0))
            .unwrap_or_else(|| "Please go on.".into());
        ElizaReply {
            text,
            key: "xnone".into(),
            finished: false,
        }
    }
}

fn capitalise(s: &str) -> String {
    let t = s.trim();
    let mut c = t.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}
