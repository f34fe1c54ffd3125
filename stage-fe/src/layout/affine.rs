//! Affine expressions of named design variables: `"s"`, `"-s"`, `"150 - w_e/2"`,
//! `"2*(a + b) - 3"`. Parsed once into a constant plus coefficients, so every dimension of a
//! layout is evaluated, bounded over the variables' box and differentiated exactly.

use thiserror::Error;

/// `constant_mm + sum(coefficient * variable)`, variables by index (all in mm).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Affine {
    pub constant_mm: f64,
    /// (variable index, coefficient), each variable at most once.
    pub terms: Vec<(usize, f64)>,
}

/// Why an expression does not parse.
#[derive(Debug, Error, PartialEq)]
pub enum ExprError {
    #[error("unknown variable '{name}' (variables: {known})")]
    UnknownVariable { name: String, known: String },
    #[error(
        "'{0}' is not affine: a product needs a number on one side, a quotient a number below"
    )]
    NotAffine(String),
    #[error("unexpected '{found}' at character {at} of '{text}'")]
    Syntax {
        found: String,
        at: usize,
        text: String,
    },
    #[error("division by zero in '{0}'")]
    DivisionByZero(String),
}

impl Affine {
    pub fn constant(mm: f64) -> Self {
        Affine {
            constant_mm: mm,
            terms: Vec::new(),
        }
    }

    pub fn variable(index: usize) -> Self {
        Affine {
            constant_mm: 0.0,
            terms: vec![(index, 1.0)],
        }
    }

    /// Parses `text` over the variables `names`.
    pub fn parse(text: &str, names: &[String]) -> Result<Self, ExprError> {
        let mut p = Parser {
            text,
            chars: text.char_indices().collect(),
            at: 0,
            names,
        };
        let e = p.expr()?;
        p.skip_space();
        if let Some(&(i, c)) = p.chars.get(p.at) {
            return Err(p.syntax(i, c.to_string()));
        }
        Ok(e)
    }

    /// The value in metres at `values_mm`. The constant first, then the terms in order, each
    /// converted to metres before it is added, so `150 - 0.5 w_e` gives the same double as
    /// `0.5 * 0.3 - 0.5 * (w_e * 1e-3)`.
    pub fn eval_m(&self, values_mm: &[f64]) -> f64 {
        self.terms
            .iter()
            .fold(self.constant_mm * 1e-3, |acc, &(i, c)| {
                acc + c * (values_mm[i] * 1e-3)
            })
    }

    /// The value in mm at `values_mm`.
    pub fn eval_mm(&self, values_mm: &[f64]) -> f64 {
        self.terms
            .iter()
            .fold(self.constant_mm, |acc, &(i, c)| acc + c * values_mm[i])
    }

    /// The exact [min, max] over the box `bounds_mm` of the variables.
    pub fn range_mm(&self, bounds_mm: &[[f64; 2]]) -> [f64; 2] {
        self.terms
            .iter()
            .fold([self.constant_mm; 2], |[lo, hi], &(i, c)| {
                let [a, b] = bounds_mm[i].map(|v| c * v);
                [lo + a.min(b), hi + a.max(b)]
            })
    }

    pub fn is_constant(&self) -> bool {
        self.terms.is_empty()
    }

    /// `self + k * other`.
    pub fn plus(&self, k: f64, other: &Affine) -> Affine {
        let mut out = self.clone();
        out.constant_mm += k * other.constant_mm;
        for &(i, c) in &other.terms {
            match out.terms.iter_mut().find(|(j, _)| *j == i) {
                Some((_, d)) => *d += k * c,
                None => out.terms.push((i, k * c)),
            }
        }
        out.terms.retain(|(_, c)| *c != 0.0);
        out
    }

    pub fn scaled(&self, k: f64) -> Affine {
        Affine::default().plus(k, self)
    }

    /// The expression written back with the variables' names ("150 - 0.5*w_e_mm").
    pub fn display(&self, names: &[String]) -> String {
        let mut out = String::new();
        if self.constant_mm != 0.0 || self.terms.is_empty() {
            out.push_str(&format!("{}", self.constant_mm));
        }
        for &(i, c) in &self.terms {
            let sign = if c < 0.0 { "-" } else { "+" };
            let mag = c.abs();
            let term = if mag == 1.0 {
                names[i].clone()
            } else {
                format!("{mag}*{}", names[i])
            };
            out = if out.is_empty() {
                if c < 0.0 {
                    format!("-{term}")
                } else {
                    term
                }
            } else {
                format!("{out} {sign} {term}")
            };
        }
        out
    }
}

struct Parser<'a> {
    text: &'a str,
    chars: Vec<(usize, char)>,
    at: usize,
    names: &'a [String],
}

impl Parser<'_> {
    fn skip_space(&mut self) {
        while self
            .chars
            .get(self.at)
            .is_some_and(|(_, c)| c.is_whitespace())
        {
            self.at += 1;
        }
    }

    fn peek(&mut self) -> Option<char> {
        self.skip_space();
        self.chars.get(self.at).map(|&(_, c)| c)
    }

    fn syntax(&self, at: usize, found: String) -> ExprError {
        ExprError::Syntax {
            found,
            at,
            text: self.text.to_string(),
        }
    }

    fn end_error(&self) -> ExprError {
        self.syntax(self.text.len(), "end of expression".into())
    }

    fn expr(&mut self) -> Result<Affine, ExprError> {
        let mut acc = self.term()?;
        while let Some(c @ ('+' | '-')) = self.peek() {
            self.at += 1;
            let rhs = self.term()?;
            acc = acc.plus(if c == '+' { 1.0 } else { -1.0 }, &rhs);
        }
        Ok(acc)
    }

    fn term(&mut self) -> Result<Affine, ExprError> {
        let mut acc = self.factor()?;
        while let Some(c @ ('*' | '/')) = self.peek() {
            self.at += 1;
            let rhs = self.factor()?;
            acc = if c == '*' {
                match (acc.is_constant(), rhs.is_constant()) {
                    (_, true) => acc.scaled(rhs.constant_mm),
                    (true, false) => rhs.scaled(acc.constant_mm),
                    _ => return Err(ExprError::NotAffine(self.text.into())),
                }
            } else {
                if !rhs.is_constant() {
                    return Err(ExprError::NotAffine(self.text.into()));
                }
                if rhs.constant_mm == 0.0 {
                    return Err(ExprError::DivisionByZero(self.text.into()));
                }
                acc.scaled(1.0 / rhs.constant_mm)
            };
        }
        Ok(acc)
    }

    fn factor(&mut self) -> Result<Affine, ExprError> {
        let Some(c) = self.peek() else {
            return Err(self.end_error());
        };
        let start = self.at;
        if c == '-' || c == '+' {
            self.at += 1;
            let f = self.factor()?;
            return Ok(if c == '-' { f.scaled(-1.0) } else { f });
        }
        if c == '(' {
            self.at += 1;
            let e = self.expr()?;
            return match self.peek() {
                Some(')') => {
                    self.at += 1;
                    Ok(e)
                }
                Some(other) => Err(self.syntax(self.chars[self.at].0, other.to_string())),
                None => Err(self.end_error()),
            };
        }
        if c.is_ascii_digit() || c == '.' {
            let token = self.take(|c, prev| {
                c.is_ascii_digit()
                    || c == '.'
                    || c == 'e'
                    || c == 'E'
                    || ((c == '-' || c == '+') && matches!(prev, Some('e' | 'E')))
            });
            return token
                .parse::<f64>()
                .map(Affine::constant)
                .map_err(|_| self.syntax(self.chars[start].0, token));
        }
        if c.is_alphabetic() || c == '_' {
            let name = self.take(|c, _| c.is_alphanumeric() || c == '_');
            return match self.names.iter().position(|n| *n == name) {
                Some(i) => Ok(Affine::variable(i)),
                None => Err(ExprError::UnknownVariable {
                    name,
                    known: if self.names.is_empty() {
                        "none declared".into()
                    } else {
                        self.names.join(", ")
                    },
                }),
            };
        }
        Err(self.syntax(self.chars[start].0, c.to_string()))
    }

    /// The longest run of characters from here that `accept` (given the previous one) takes.
    fn take(&mut self, accept: impl Fn(char, Option<char>) -> bool) -> String {
        let mut out = String::new();
        while let Some(&(_, c)) = self.chars.get(self.at) {
            if !accept(c, out.chars().last()) {
                break;
            }
            out.push(c);
            self.at += 1;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        ["s", "w_e", "h"].map(String::from).to_vec()
    }

    #[test]
    fn affine_forms_parse_to_their_coefficients() {
        let n = names();
        let e = Affine::parse("150 - w_e/2", &n).unwrap();
        assert_eq!(e.constant_mm, 150.0);
        assert_eq!(e.terms, vec![(1, -0.5)]);
        let e = Affine::parse("-s", &n).unwrap();
        assert_eq!(e.terms, vec![(0, -1.0)]);
        let e = Affine::parse("2*(s + h) - 3 + 1.5e1 * w_e - s", &n).unwrap();
        assert_eq!(e.constant_mm, -3.0);
        assert_eq!(e.terms, vec![(0, 1.0), (2, 2.0), (1, 15.0)]);
        assert_eq!(e.eval_mm(&[1.0, 2.0, 3.0]), -3.0 + 1.0 + 6.0 + 30.0);
        assert_eq!(
            e.range_mm(&[[0.0, 1.0], [0.0, 1.0], [-1.0, 1.0]]),
            [-5.0, 15.0]
        );
        assert_eq!(Affine::parse("12", &n).unwrap(), Affine::constant(12.0));
    }

    #[test]
    fn bad_expressions_say_why() {
        let n = names();
        let err = Affine::parse("s2 + 1", &n).unwrap_err().to_string();
        assert!(
            err.contains("unknown variable 's2'") && err.contains("w_e"),
            "{err}"
        );
        let err = Affine::parse("s * h", &n).unwrap_err().to_string();
        assert!(err.contains("not affine"), "{err}");
        let err = Affine::parse("s + ", &n).unwrap_err().to_string();
        assert!(err.contains("end of expression"), "{err}");
        let err = Affine::parse("(s + 1", &n).unwrap_err().to_string();
        assert!(err.contains("end of expression"), "{err}");
        let err = Affine::parse("s $ 1", &n).unwrap_err().to_string();
        assert!(err.contains("'$'"), "{err}");
        assert!(Affine::parse("s / 0", &n).is_err());
    }

    #[test]
    fn metres_match_the_grid_family_arithmetic() {
        // The perimeter rib's centre as the grid family computed it in metres.
        let e = Affine::parse("150 - 0.5*w_e", &names()).unwrap();
        let w_e_mm = 4.61;
        assert_eq!(
            e.eval_m(&[0.0, w_e_mm, 0.0]),
            0.5 * (300.0 * 1e-3) - 0.5 * (w_e_mm * 1e-3)
        );
        assert_eq!(e.display(&names()), "150 - 0.5*w_e");
    }
}
