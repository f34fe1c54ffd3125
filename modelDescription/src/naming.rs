//! The `variableNamingConvention="structured"` grammar (FMI 2.0 section 2.2.9):
//!
//! ```text
//! name          = identifier | "der(" identifier ["," unsignedInteger] ")"
//! identifier    = bname [arrayIndices] {"." bname [arrayIndices]}
//! bname         = nondigit {digit | nondigit} | qname
//! qname         = "'" (qchar | escape) {qchar | escape} "'"
//! arrayIndices  = "[" unsignedInteger {"," unsignedInteger} "]"
//! ```

/// Whether `name` is legal under the structured naming convention.
pub fn is_structured_name(name: &str) -> bool {
    let mut p = Parser {
        s: name.as_bytes(),
        at: 0,
    };
    let ok = if p.eat_str("der(") {
        p.identifier() && (!p.eat(b',') || p.unsigned_integer()) && p.eat(b')')
    } else {
        p.identifier()
    };
    ok && p.at == p.s.len()
}

struct Parser<'a> {
    s: &'a [u8],
    at: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<u8> {
        self.s.get(self.at).copied()
    }

    fn eat(&mut self, c: u8) -> bool {
        let hit = self.peek() == Some(c);
        self.at += usize::from(hit);
        hit
    }

    fn eat_str(&mut self, text: &str) -> bool {
        let hit = self.s[self.at..].starts_with(text.as_bytes());
        if hit {
            self.at += text.len();
        }
        hit
    }

    fn identifier(&mut self) -> bool {
        loop {
            if !self.bname() {
                return false;
            }
            if self.peek() == Some(b'[') && !self.array_indices() {
                return false;
            }
            if !self.eat(b'.') {
                return true;
            }
        }
    }

    fn bname(&mut self) -> bool {
        match self.peek() {
            Some(b'\'') => self.qname(),
            Some(c) if is_nondigit(c) => {
                while self
                    .peek()
                    .is_some_and(|c| is_nondigit(c) || c.is_ascii_digit())
                {
                    self.at += 1;
                }
                true
            }
            _ => false,
        }
    }

    fn qname(&mut self) -> bool {
        self.at += 1; // opening quote
        let start = self.at;
        loop {
            match self.peek() {
                Some(b'\'') if self.at > start => {
                    self.at += 1;
                    return true;
                }
                Some(b'\\') => {
                    let escaped = self.s.get(self.at + 1).copied();
                    if !escaped.is_some_and(|c| b"'\"?\\abfnrtv".contains(&c)) {
                        return false;
                    }
                    self.at += 2;
                }
                Some(c) if is_qchar(c) => self.at += 1,
                _ => return false,
            }
        }
    }

    fn array_indices(&mut self) -> bool {
        self.at += 1; // '['
        loop {
            if !self.unsigned_integer() {
                return false;
            }
            if self.eat(b']') {
                return true;
            }
            if !self.eat(b',') {
                return false;
            }
        }
    }

    fn unsigned_integer(&mut self) -> bool {
        let start = self.at;
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.at += 1;
        }
        self.at > start
    }
}

fn is_nondigit(c: u8) -> bool {
    c == b'_' || c.is_ascii_alphabetic()
}

fn is_qchar(c: u8) -> bool {
    is_nondigit(c) || c.is_ascii_digit() || b"!#$%&()*+,-./:;<>=?@[]^{}|~ ".contains(&c)
}

#[cfg(test)]
mod tests {
    use super::is_structured_name;

    #[test]
    fn legal_names() {
        // Examples from FMI 2.0 section 2.2.9 and our FMU's variables.
        for name in [
            "a",
            "setpoint.z",
            "force_ext[1]",
            "x[1,2].y",
            "der(x)",
            "der(a.b[3],2)",
            "'a+b'",
            "a.'x y'.c",
            "_x1",
        ] {
            assert!(is_structured_name(name), "{name}");
        }
    }

    #[test]
    fn illegal_names() {
        for name in [
            "", "1a", "a.", ".a", "a[]", "a[1", "a[x]", "a b", "der(x", "der()", "''", "'a",
            "a..b", "x[1] ", "a-b",
        ] {
            assert!(!is_structured_name(name), "{name}");
        }
    }
}
