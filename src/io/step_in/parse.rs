//! ISO 10303-21 (STEP "Part 21") exchange-structure parser.
//!
//! The parser is iterative (an explicit stack instead of recursion), so a file with
//! deeply nested parentheses cannot overflow the call stack; the nesting depth, the
//! number of entity instances and the file size are bounded by [`StepLimits`].
//! Errors name the line and, inside the DATA section, the entity instance.
use super::StepLimits;
use std::collections::HashMap;

/// One parameter of an entity record.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Param {
    /// `#123`
    Ref(u64),
    /// integer literal
    Int(i64),
    /// real literal
    Real(f64),
    /// string literal (with `''` decoded)
    Str(String),
    /// enumeration `.NAME.` (without the dots)
    Enum(String),
    /// binary literal `"..."`
    Binary(String),
    /// `$`
    Null,
    /// `*`
    Derived,
    /// `( ... )`
    List(Vec<Param>),
    /// typed parameter `NAME(...)`, e.g. `LENGTH_MEASURE(1.E-07)`
    Typed(String, Vec<Param>),
}

/// One record `NAME(params)` of a simple or complex entity instance.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Record {
    pub name: String,
    pub params: Vec<Param>,
}

/// An entity instance of the DATA section.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Entity {
    /// line of the `#id =` in the file (1-based)
    pub line: u32,
    /// one record for a simple instance, several for a complex one
    pub records: Vec<Record>,
    /// whether the instance was written as a complex `( A() B() )` instance
    pub complex: bool,
}

/// The parsed exchange structure.
#[derive(Debug, Default)]
pub(crate) struct StepFile {
    pub header: Vec<Record>,
    pub entities: HashMap<u64, Entity>,
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Keyword(String),
    EntityName(u64),
    Int(i64),
    Real(f64),
    Str(String),
    Enum(String),
    Binary(String),
    Dollar,
    Star,
    Open,
    Close,
    Comma,
    Semi,
    Equals,
    Eof,
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::Keyword(k) => format!("keyword {k}"),
        Tok::EntityName(n) => format!("#{n}"),
        Tok::Int(i) => format!("integer {i}"),
        Tok::Real(r) => format!("real {r}"),
        Tok::Str(_) => "a string".to_string(),
        Tok::Enum(e) => format!(".{e}."),
        Tok::Binary(_) => "a binary literal".to_string(),
        Tok::Dollar => "'$'".to_string(),
        Tok::Star => "'*'".to_string(),
        Tok::Open => "'('".to_string(),
        Tok::Close => "')'".to_string(),
        Tok::Comma => "','".to_string(),
        Tok::Semi => "';'".to_string(),
        Tok::Equals => "'='".to_string(),
        Tok::Eof => "the end of the file".to_string(),
    }
}

struct Lexer<'a> {
    s: &'a [u8],
    pos: usize,
    line: u32,
}

impl<'a> Lexer<'a> {
    fn new(s: &'a [u8]) -> Self {
        Lexer { s, pos: 0, line: 1 }
    }

    fn peek_byte(&self) -> Option<u8> {
        self.s.get(self.pos).copied()
    }

    fn skip_ws(&mut self) -> Result<(), String> {
        loop {
            match self.peek_byte() {
                Some(b'\n') => {
                    self.line += 1;
                    self.pos += 1;
                }
                Some(b' ' | b'\t' | b'\r' | 0x0c) => self.pos += 1,
                Some(b'/') if self.s.get(self.pos + 1) == Some(&b'*') => {
                    let start = self.line;
                    self.pos += 2;
                    loop {
                        match self.peek_byte() {
                            None => return Err(format!("line {start}: comment not closed before the end of the file")),
                            Some(b'*') if self.s.get(self.pos + 1) == Some(&b'/') => {
                                self.pos += 2;
                                break;
                            }
                            Some(b'\n') => {
                                self.line += 1;
                                self.pos += 1;
                            }
                            Some(_) => self.pos += 1,
                        }
                    }
                }
                _ => return Ok(()),
            }
        }
    }

    /// Next token and the line it starts on.
    fn next(&mut self) -> Result<(Tok, u32), String> {
        self.skip_ws()?;
        let line = self.line;
        let Some(c) = self.peek_byte() else {
            return Ok((Tok::Eof, line));
        };
        let tok = match c {
            b'(' => {
                self.pos += 1;
                Tok::Open
            }
            b')' => {
                self.pos += 1;
                Tok::Close
            }
            b',' => {
                self.pos += 1;
                Tok::Comma
            }
            b';' => {
                self.pos += 1;
                Tok::Semi
            }
            b'=' => {
                self.pos += 1;
                Tok::Equals
            }
            b'$' => {
                self.pos += 1;
                Tok::Dollar
            }
            b'*' => {
                self.pos += 1;
                Tok::Star
            }
            b'#' => {
                self.pos += 1;
                let start = self.pos;
                while matches!(self.peek_byte(), Some(b'0'..=b'9')) {
                    self.pos += 1;
                }
                let digits = &self.s[start..self.pos];
                if digits.is_empty() {
                    return Err(format!("line {line}: '#' not followed by an instance number"));
                }
                let text = String::from_utf8_lossy(digits);
                let n = text.parse::<u64>().map_err(|_| format!("line {line}: instance number #{text} is too large"))?;
                Tok::EntityName(n)
            }
            b'\'' => {
                self.pos += 1;
                let mut out = Vec::new();
                loop {
                    match self.peek_byte() {
                        None => return Err(format!("line {line}: string not closed before the end of the file")),
                        Some(b'\'') => {
                            if self.s.get(self.pos + 1) == Some(&b'\'') {
                                out.push(b'\'');
                                self.pos += 2;
                            } else {
                                self.pos += 1;
                                break;
                            }
                        }
                        Some(b) => {
                            if b == b'\n' {
                                self.line += 1;
                            }
                            if b != b'\n' && b != b'\r' {
                                out.push(b);
                            }
                            self.pos += 1;
                        }
                    }
                }
                Tok::Str(String::from_utf8_lossy(&out).into_owned())
            }
            b'"' => {
                self.pos += 1;
                let start = self.pos;
                loop {
                    match self.peek_byte() {
                        None => return Err(format!("line {line}: binary literal not closed before the end of the file")),
                        Some(b'"') => break,
                        Some(b'0'..=b'9' | b'A'..=b'F' | b'a'..=b'f') => self.pos += 1,
                        Some(_) => return Err(format!("line {line}: invalid character in binary literal")),
                    }
                }
                let text = String::from_utf8_lossy(&self.s[start..self.pos]).into_owned();
                self.pos += 1;
                Tok::Binary(text)
            }
            b'.' if matches!(self.s.get(self.pos + 1), Some(b'A'..=b'Z' | b'a'..=b'z' | b'_')) => {
                self.pos += 1;
                let start = self.pos;
                while matches!(self.peek_byte(), Some(b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'_')) {
                    self.pos += 1;
                }
                let name = String::from_utf8_lossy(&self.s[start..self.pos]).to_ascii_uppercase();
                if self.peek_byte() != Some(b'.') {
                    return Err(format!("line {line}: enumeration .{name} not closed by '.'"));
                }
                self.pos += 1;
                Tok::Enum(name)
            }
            b'+' | b'-' | b'.' | b'0'..=b'9' => self.number(line)?,
            b'A'..=b'Z' | b'a'..=b'z' | b'_' | b'!' => {
                let start = self.pos;
                self.pos += 1;
                while matches!(self.peek_byte(), Some(b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'_' | b'-')) {
                    self.pos += 1;
                }
                Tok::Keyword(String::from_utf8_lossy(&self.s[start..self.pos]).to_ascii_uppercase())
            }
            other => {
                let shown = if other.is_ascii_graphic() { format!("'{}'", other as char) } else { format!("byte 0x{other:02x}") };
                return Err(format!("line {line}: unexpected {shown}"));
            }
        };
        Ok((tok, line))
    }

    fn number(&mut self, line: u32) -> Result<Tok, String> {
        let start = self.pos;
        if matches!(self.peek_byte(), Some(b'+' | b'-')) {
            self.pos += 1;
        }
        let mut digits = 0usize;
        let mut real = false;
        while matches!(self.peek_byte(), Some(b'0'..=b'9')) {
            self.pos += 1;
            digits += 1;
        }
        if self.peek_byte() == Some(b'.') {
            real = true;
            self.pos += 1;
            while matches!(self.peek_byte(), Some(b'0'..=b'9')) {
                self.pos += 1;
                digits += 1;
            }
        }
        if digits == 0 {
            return Err(format!("line {line}: malformed number"));
        }
        if matches!(self.peek_byte(), Some(b'e' | b'E')) {
            real = true;
            self.pos += 1;
            if matches!(self.peek_byte(), Some(b'+' | b'-')) {
                self.pos += 1;
            }
            let mut exp_digits = 0;
            while matches!(self.peek_byte(), Some(b'0'..=b'9')) {
                self.pos += 1;
                exp_digits += 1;
            }
            if exp_digits == 0 {
                return Err(format!("line {line}: malformed exponent in number"));
            }
        }
        let text = String::from_utf8_lossy(&self.s[start..self.pos]);
        if real {
            let v: f64 = text.parse().map_err(|_| format!("line {line}: malformed real {text}"))?;
            if !v.is_finite() {
                return Err(format!("line {line}: real {text} is not finite"));
            }
            Ok(Tok::Real(v))
        } else {
            match text.parse::<i64>() {
                Ok(v) => Ok(Tok::Int(v)),
                // integers beyond i64 are kept as reals rather than rejected
                Err(_) => text.parse::<f64>().map(Tok::Real).map_err(|_| format!("line {line}: malformed integer {text}")),
            }
        }
    }
}

struct Parser<'a> {
    lx: Lexer<'a>,
    limits: StepLimits,
    peeked: Option<(Tok, u32)>,
}

impl<'a> Parser<'a> {
    fn next(&mut self) -> Result<(Tok, u32), String> {
        match self.peeked.take() {
            Some(t) => Ok(t),
            None => self.lx.next(),
        }
    }

    fn peek(&mut self) -> Result<&Tok, String> {
        if self.peeked.is_none() {
            self.peeked = Some(self.lx.next()?);
        }
        match &self.peeked {
            Some((t, _)) => Ok(t),
            None => Err("internal parser state".to_string()),
        }
    }

    fn want(&mut self, want: Tok, ctx: &str) -> Result<(), String> {
        let (t, line) = self.next()?;
        if t == want {
            Ok(())
        } else if t == Tok::Eof {
            Err(format!("{ctx}: the file is truncated (ends where {} was expected)", describe(&want)))
        } else {
            Err(format!("{}: expected {}, found {}", at(ctx, line), describe(&want), describe(&t)))
        }
    }

    /// Parses parameters after an opening parenthesis up to the matching one.
    fn params(&mut self, ctx: &str, base_depth: usize) -> Result<Vec<Param>, String> {
        // stack of (parent list, typed-parameter name of the list being filled)
        let mut stack: Vec<(Vec<Param>, Option<String>)> = Vec::new();
        let mut cur: Vec<Param> = Vec::new();
        let mut need_sep = false;
        loop {
            let (tok, line) = self.next()?;
            let value = match tok {
                Tok::Close => {
                    match stack.pop() {
                        None => return Ok(cur),
                        Some((mut parent, typed)) => {
                            let done = std::mem::take(&mut cur);
                            parent.push(match typed {
                                Some(name) => Param::Typed(name, done),
                                None => Param::List(done),
                            });
                            cur = parent;
                        }
                    }
                    need_sep = true;
                    continue;
                }
                Tok::Comma => {
                    if !need_sep {
                        return Err(format!("{}: unexpected ','", at(ctx, line)));
                    }
                    need_sep = false;
                    continue;
                }
                Tok::Eof => {
                    return Err(format!("{ctx}: the file is truncated inside this instance's parameter list"));
                }
                Tok::Semi | Tok::Equals => {
                    return Err(format!("{}: unexpected {} inside a parameter list (missing ')'?)", at(ctx, line), describe(&tok)));
                }
                _ if need_sep => {
                    return Err(format!("{}: expected ',' or ')', found {}", at(ctx, line), describe(&tok)));
                }
                Tok::Open | Tok::Keyword(_) => {
                    let typed = match tok {
                        Tok::Keyword(k) => {
                            self.want(Tok::Open, ctx)?;
                            Some(k)
                        }
                        _ => None,
                    };
                    if base_depth + stack.len() + 1 >= self.limits.max_nesting {
                        return Err(format!("{}: parameters nested deeper than the limit of {} levels", at(ctx, line), self.limits.max_nesting));
                    }
                    stack.push((std::mem::take(&mut cur), typed));
                    need_sep = false;
                    continue;
                }
                Tok::EntityName(n) => Param::Ref(n),
                Tok::Int(i) => Param::Int(i),
                Tok::Real(r) => Param::Real(r),
                Tok::Str(s) => Param::Str(s),
                Tok::Enum(e) => Param::Enum(e),
                Tok::Binary(b) => Param::Binary(b),
                Tok::Dollar => Param::Null,
                Tok::Star => Param::Derived,
            };
            cur.push(value);
            need_sep = true;
        }
    }

    fn record(&mut self, name: String, ctx: &str, depth: usize) -> Result<Record, String> {
        self.want(Tok::Open, ctx)?;
        let params = self.params(ctx, depth)?;
        Ok(Record { name, params })
    }

    fn header(&mut self, out: &mut Vec<Record>) -> Result<(), String> {
        loop {
            let (tok, line) = self.next()?;
            match tok {
                Tok::Keyword(k) if k == "ENDSEC" => {
                    self.want(Tok::Semi, "HEADER section")?;
                    return Ok(());
                }
                Tok::Keyword(k) => {
                    let ctx = format!("header entry {k} (line {line})");
                    let rec = self.record(k, &ctx, 0)?;
                    self.want(Tok::Semi, &ctx)?;
                    out.push(rec);
                }
                Tok::Eof => return Err("the file is truncated inside the HEADER section".to_string()),
                other => return Err(format!("line {line}: unexpected {} in the HEADER section", describe(&other))),
            }
        }
    }

    fn data(&mut self, out: &mut HashMap<u64, Entity>, last: &mut Option<(u64, u32)>) -> Result<(), String> {
        // optional DATA parameters (edition 3): DATA('name', ('schema'));
        if *self.peek()? == Tok::Open {
            self.next()?;
            self.params("DATA section header", 0)?;
        }
        self.want(Tok::Semi, "DATA section header")?;
        loop {
            let (tok, line) = self.next()?;
            match tok {
                Tok::Keyword(k) if k == "ENDSEC" => {
                    self.want(Tok::Semi, "end of the DATA section")?;
                    return Ok(());
                }
                Tok::EntityName(id) => {
                    let ctx = format!("entity #{id} (line {line})");
                    self.want(Tok::Equals, &ctx)?;
                    let (t, l2) = self.next()?;
                    let entity = match t {
                        Tok::Keyword(k) => {
                            let rec = self.record(k, &ctx, 0)?;
                            Entity { line, records: vec![rec], complex: false }
                        }
                        Tok::Open => {
                            let mut records = Vec::new();
                            loop {
                                let (t3, l3) = self.next()?;
                                match t3 {
                                    Tok::Close => break,
                                    Tok::Keyword(k) => records.push(self.record(k, &ctx, 1)?),
                                    Tok::Eof => {
                                        return Err(format!("{ctx}: the file is truncated inside this complex instance"));
                                    }
                                    other => {
                                        return Err(format!("{ctx} (line {l3}): expected a record name in the complex instance, found {}", describe(&other)));
                                    }
                                }
                            }
                            if records.is_empty() {
                                return Err(format!("{ctx}: empty complex instance"));
                            }
                            Entity { line, records, complex: true }
                        }
                        Tok::Eof => return Err(format!("{ctx}: the file is truncated after '='")),
                        other => return Err(format!("{ctx} (line {l2}): expected a record name after '=', found {}", describe(&other))),
                    };
                    self.want(Tok::Semi, &ctx)?;
                    if let Some(prev) = out.get(&id) {
                        return Err(format!("entity #{id} is defined twice (lines {} and {line})", prev.line));
                    }
                    if out.len() >= self.limits.max_entities {
                        return Err(format!("{ctx}: more than the limit of {} entity instances", self.limits.max_entities));
                    }
                    out.insert(id, entity);
                    *last = Some((id, line));
                }
                Tok::Eof => {
                    let after = match last {
                        Some((id, l)) => format!(" (last complete entity: #{id}, line {l})"),
                        None => String::new(),
                    };
                    return Err(format!("the file is truncated: the DATA section is not closed by ENDSEC{after}"));
                }
                other => return Err(format!("line {line}: expected an entity instance '#n = ...' in the DATA section, found {}", describe(&other))),
            }
        }
    }
}

/// Parses a whole exchange structure.
/// `ctx` with the line of a token appended, unless `ctx` already ends with that line.
fn at(ctx: &str, line: u32) -> String {
    let tag = format!("(line {line})");
    if ctx.ends_with(&tag) {
        ctx.to_string()
    } else {
        format!("{ctx} {tag}")
    }
}

pub(crate) fn parse(bytes: &[u8], limits: StepLimits) -> Result<StepFile, String> {
    let mut p = Parser { lx: Lexer::new(bytes), limits, peeked: None };
    let (first, line) = p.next().map_err(|e| format!("not a STEP file: {e}"))?;
    match first {
        Tok::Keyword(k) if k == "ISO-10303-21" => {}
        Tok::Eof => return Err("the file is empty".to_string()),
        other => return Err(format!("not a STEP (ISO 10303-21) file: it should start with 'ISO-10303-21;', found {} at line {line}", describe(&other))),
    }
    p.want(Tok::Semi, "file start")?;
    let mut file = StepFile::default();
    let mut seen_data = false;
    let mut last = None;
    loop {
        let (tok, line) = p.next()?;
        match tok {
            Tok::Keyword(k) if k == "HEADER" => {
                p.want(Tok::Semi, "HEADER")?;
                let mut h = Vec::new();
                p.header(&mut h)?;
                file.header.extend(h);
            }
            Tok::Keyword(k) if k == "DATA" => {
                seen_data = true;
                p.data(&mut file.entities, &mut last)?;
            }
            Tok::Keyword(k) if k == "ANCHOR" || k == "REFERENCE" || k == "SIGNATURE" => {
                // edition-3 sections we do not use: skip to ENDSEC
                loop {
                    let (t, _) = p.next()?;
                    match t {
                        Tok::Keyword(e) if e == "ENDSEC" => break,
                        Tok::Eof => return Err(format!("the file is truncated inside the {k} section")),
                        _ => {}
                    }
                }
                p.want(Tok::Semi, &k)?;
            }
            Tok::Keyword(k) if k == "END-ISO-10303-21" => {
                p.want(Tok::Semi, "END-ISO-10303-21")?;
                break;
            }
            Tok::Eof => {
                if seen_data {
                    return Err("the file is truncated: END-ISO-10303-21; is missing".to_string());
                }
                return Err("the file is truncated: no DATA section".to_string());
            }
            other => return Err(format!("line {line}: expected HEADER, DATA or END-ISO-10303-21, found {}", describe(&other))),
        }
    }
    if !seen_data {
        return Err("the file has no DATA section".to_string());
    }
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim() -> StepLimits {
        StepLimits::default()
    }

    #[test]
    fn simple_and_complex_entities() {
        let src = b"ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION((('x')),'2;1');\nENDSEC;\nDATA;\n\
            #1 = CARTESIAN_POINT('a''b',(0.,1.5E1,-2));\n/* comment */\n\
            #2 = ( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) );\n\
            #3 = UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE(1.E-07),#2,'d',$);\nENDSEC;\nEND-ISO-10303-21;\n";
        let f = parse(src, lim());
        assert!(f.is_ok(), "{:?}", f.err());
        let Ok(f) = f else { return };
        assert_eq!(f.entities.len(), 3);
        let e1 = &f.entities[&1];
        assert_eq!(e1.records[0].name, "CARTESIAN_POINT");
        assert_eq!(e1.records[0].params[0], Param::Str("a'b".into()));
        assert_eq!(e1.records[0].params[1], Param::List(vec![Param::Real(0.0), Param::Real(15.0), Param::Int(-2)]));
        assert!(f.entities[&2].complex);
        assert_eq!(f.entities[&2].records.len(), 3);
        assert_eq!(f.entities[&3].records[0].params[0], Param::Typed("LENGTH_MEASURE".into(), vec![Param::Real(1e-7)]));
        assert_eq!(f.entities[&2].line, 8);
    }

    #[test]
    fn truncation_and_garbage() {
        let e = parse(b"ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#1 = CARTESIAN_POINT('',(0.,", lim()).err().unwrap_or_default();
        assert!(e.contains("#1") && e.contains("truncated"), "{e}");
        let e = parse(b"\x00\x01garbage", lim()).err().unwrap_or_default();
        assert!(e.contains("not a STEP"), "{e}");
        let e = parse(b"ISO-10303-21;\nDATA;\n#1=A(1);\n#2=B(2);\n", lim()).err().unwrap_or_default();
        assert!(e.contains("#2") && e.contains("truncated"), "{e}");
    }

    #[test]
    fn nesting_is_bounded() {
        let mut s = String::from("ISO-10303-21;\nDATA;\n#1 = X(");
        for _ in 0..100_000 {
            s.push('(');
        }
        let e = parse(s.as_bytes(), lim()).err().unwrap_or_default();
        assert!(e.contains("#1") && e.contains("nested"), "{e}");
    }
}
