//! Stage helpers for the post-pass: a small lexer for the DATA section of the text
//! truck-stepio writes. Takes the text and returns its `#id = body` records
//! ([`parse_data`]), a record's parameters ([`simple`], [`complex_parts`],
//! [`split_top`]) and references ([`get_ref`], [`get_refs`]); [`Records`] holds the
//! records while [`super::rewrite`] replaces and adds them.
use crate::error::{Error, Result};
use std::collections::BTreeMap;

// ---------------------------------------------------------------------------
// entity-level rewriting of the truck-stepio text

pub(super) fn internal(m: impl Into<String>) -> Error {
    Error::Geometry(format!("STEP writer: unexpected output structure ({})", m.into()))
}

/// The `#id = body` records of the DATA section, in file order.
pub(super) fn parse_data(text: &str) -> Result<BTreeMap<usize, String>> {
    let start = text.find("\nDATA;").ok_or_else(|| internal("no DATA section"))? + "\nDATA;".len();
    let bytes = text.as_bytes();
    let mut out = BTreeMap::new();
    let mut i = start;
    loop {
        while i < bytes.len() && bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        if i >= bytes.len() {
            return Err(internal("DATA section not closed"));
        }
        if text[i..].starts_with("ENDSEC;") {
            break;
        }
        // one statement up to ';' outside strings
        let st = i;
        let mut in_str = false;
        while i < bytes.len() {
            let c = bytes[i];
            if in_str {
                if c == b'\'' {
                    if bytes.get(i + 1) == Some(&b'\'') {
                        i += 1;
                    } else {
                        in_str = false;
                    }
                }
            } else if c == b'\'' {
                in_str = true;
            } else if c == b';' {
                break;
            }
            i += 1;
        }
        if i >= bytes.len() {
            return Err(internal("unterminated record"));
        }
        let stmt = &text[st..i];
        i += 1;
        let (lhs, rhs) = stmt.split_once('=').ok_or_else(|| internal(format!("record without '=': {stmt}")))?;
        let id = lhs.trim().strip_prefix('#').and_then(|x| x.parse::<usize>().ok()).ok_or_else(|| internal(format!("bad record id: {lhs}")))?;
        if out.insert(id, rhs.trim().to_string()).is_some() {
            return Err(internal(format!("duplicate record #{id}")));
        }
    }
    Ok(out)
}

/// Split a parameter list body at top-level commas.
fn split_top(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut depth = 0i32;
    let mut in_str = false;
    let mut cur = String::new();
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        if in_str {
            cur.push(c);
            if c == '\'' {
                if chars.peek() == Some(&'\'') {
                    cur.push('\'');
                    chars.next();
                } else {
                    in_str = false;
                }
            }
            continue;
        }
        match c {
            '\'' => {
                in_str = true;
                cur.push(c);
            }
            '(' => {
                depth += 1;
                cur.push(c);
            }
            ')' => {
                depth -= 1;
                cur.push(c);
            }
            ',' if depth == 0 => out.push(std::mem::take(&mut cur).trim().to_string()),
            _ => cur.push(c),
        }
    }
    if !cur.trim().is_empty() || !out.is_empty() {
        out.push(cur.trim().to_string());
    }
    out
}

/// `NAME(args)` of a simple record.
pub(super) fn simple(body: &str) -> Option<(&str, Vec<String>)> {
    let open = body.find('(')?;
    let name = body[..open].trim();
    if name.is_empty() || !body.ends_with(')') {
        return None;
    }
    Some((name, split_top(&body[open + 1..body.len() - 1])))
}

/// The `NAME(args)` parts of a complex record `( A(..) B(..) )`.
pub(super) fn complex_parts(body: &str) -> Option<Vec<(String, String)>> {
    let inner = body.trim().strip_prefix('(')?.strip_suffix(')')?;
    let mut parts = Vec::new();
    let mut rest = inner.trim();
    while !rest.is_empty() {
        let open = rest.find('(')?;
        let name = rest[..open].trim().to_string();
        let mut depth = 0;
        let mut in_str = false;
        let mut end = None;
        let b = rest.as_bytes();
        let mut i = open;
        while i < b.len() {
            let c = b[i];
            if in_str {
                if c == b'\'' {
                    if b.get(i + 1) == Some(&b'\'') {
                        i += 1;
                    } else {
                        in_str = false;
                    }
                }
            } else if c == b'\'' {
                in_str = true;
            } else if c == b'(' {
                depth += 1;
            } else if c == b')' {
                depth -= 1;
                if depth == 0 {
                    end = Some(i);
                    break;
                }
            }
            i += 1;
        }
        let end = end?;
        parts.push((name, rest[open + 1..end].to_string()));
        rest = rest[end + 1..].trim();
    }
    Some(parts)
}

pub(super) fn get_ref(arg: &str) -> Result<usize> {
    arg.trim().strip_prefix('#').and_then(|x| x.parse().ok()).ok_or_else(|| internal(format!("expected a reference, got '{arg}'")))
}

pub(super) fn get_refs(arg: &str) -> Result<Vec<usize>> {
    let inner = arg.trim().strip_prefix('(').and_then(|x| x.strip_suffix(')')).ok_or_else(|| internal(format!("expected a list, got '{arg}'")))?;
    split_top(inner).iter().map(|a| get_ref(a)).collect()
}

pub(super) struct Records {
    pub(super) map: BTreeMap<usize, String>,
    pub(super) next: usize,
}

impl Records {
    pub(super) fn body(&self, id: usize) -> Result<&str> {
        self.map.get(&id).map(String::as_str).ok_or_else(|| internal(format!("missing #{id}")))
    }
    pub(super) fn simple(&self, id: usize, expect: &str) -> Result<Vec<String>> {
        let body = self.body(id)?;
        match simple(body) {
            Some((name, args)) if name == expect => Ok(args),
            _ => Err(internal(format!("#{id} is not {expect}: {body}"))),
        }
    }
    pub(super) fn find_unique(&self, name: &str) -> Result<(usize, Vec<String>)> {
        let mut found = self.map.iter().filter_map(|(id, b)| match simple(b) {
            Some((n, args)) if n == name => Some((*id, args)),
            _ => None,
        });
        let first = found.next().ok_or_else(|| internal(format!("no {name}")))?;
        if found.next().is_some() {
            return Err(internal(format!("more than one {name}")));
        }
        Ok(first)
    }
    pub(super) fn set(&mut self, id: usize, body: String) {
        self.map.insert(id, body);
    }
    pub(super) fn add(&mut self, body: String) -> usize {
        let id = self.next;
        self.next += 1;
        self.map.insert(id, body);
        id
    }
    /// Reserve an id for a record written later with [`Records::set`].
    pub(super) fn reserve(&mut self) -> usize {
        let id = self.next;
        self.next += 1;
        id
    }
}
