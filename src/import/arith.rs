//! Arithmetic expressions in TAS-Paths files: a small precedence parser of our own.
//!
//! # Why our own
//! The expressions are tiny (box sizes such as `2*r + 0.05`) and their grammar is small, but
//! its details decide what a file means: where a unary minus binds, how `^` groups, what an
//! unknown name is. `meval` (used until December 2026) had the right precedences, but no
//! release since 2017 and it pulls `nom 1.2.4`, which "contains code that will be rejected by
//! a future version of Rust". The maintained evaluators differ where it matters: exmex binds a
//! unary minus tighter than `^` (`-2^2` = 4) and does not group `%` left to right, evalexpr is
//! AGPL and divides integer literals as integers (`1/4` = 0), fasteval is unmaintained too.
//! A recursive-descent parser for exactly this grammar is about two hundred lines, has no
//! dependency, and makes TAS-Paths' rules and our refusals grammar rules instead of textual
//! pre-passes (meval needed a `.5` → `0.5` rewrite and a scan for `a^b^c`).
//!
//! # The grammar
//! TAS-Paths reads values with tlibs2's LL(1) expression parser; we read the same language,
//! with two refusals and two extensions (marked):
//!
//! ```text
//! sum      = term { ("+" | "-") term }
//! term     = signed { ("*" | "/" | "%") signed }        -- left to right; % is fmod
//! signed   = { "+" | "-" } power                         -- (1)
//! power    = atom [ "^" exponent ]                       -- a second "^" is refused (2)
//! exponent = { "+" | "-" } atom                          -- (1)
//! atom     = number | name | name "(" [ sum { "," sum } ] ")" | "(" sum ")"
//! number   = digits [ "." [ digits ] ] [ exp ] | "." digits [ exp ]
//! exp      = ("e" | "E") [ "+" | "-" ] digits
//! name     = letter_or_underscore { letter_or_digit_or_underscore }
//! ```
//! So `^` binds tighter than a sign (`-2^2` = -4, as in TAS-Paths), a sign binds tighter than
//! `*`, `/`, `%` (`-7.5%2` = -1.5: TAS-Paths' -(7.5%2) is the same number for every operand,
//! as IEEE negation commutes with `*`, `/` and fmod), and `+ -` are loosest.
//! 1. Extension: TAS-Paths allows a sign only at the start of a sum; we also allow one after an
//!    operator (`2*-3`, `2^-1`, `--1`), as meval did. Files TAS-Paths reads mean the same.
//! 2. Refusal: TAS-Paths reads `a^b^c` as `(a^b)^c`, most readers as `a^(b^c)`; we ask for the
//!    parentheses. An unknown name is an error (TAS-Paths silently reads it as 0).
//!
//! Names: `pi`, `e` (extension); functions `sqrt cbrt exp ln log` (natural, as in TAS-Paths)
//! `log2 log10 abs signum sin cos tan asin acos atan sinh cosh tanh asinh acosh atanh floor
//! ceil round`, `atan2(y, x) pow(x, y) mod(x, y)` and `max(..) min(..)` of one or more
//! arguments. Trigonometric functions use radians. TAS-Paths' `erf`, `erfc` and its unit
//! constants `hbar`, `kB` are not geometry and are refused as unknown names. Nesting is
//! limited to [`MAX_DEPTH`] levels, so no input can exhaust the stack.

use std::f64::consts;

/// The deepest nesting of parentheses and calls read (TAS-Paths files nest two or three).
pub(crate) const MAX_DEPTH: usize = 64;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Token<'a> {
    Number(f64),
    Name(&'a str),
    /// One of `+ - * / % ^ ( ) ,`.
    Sym(u8),
    End,
}

impl Token<'_> {
    fn describe(&self) -> String {
        match self {
            Token::Number(v) => format!("the number {v}"),
            Token::Name(n) => format!("the name '{n}'"),
            Token::Sym(c) => format!("'{}'", *c as char),
            Token::End => "the end".into(),
        }
    }
}

/// The lexer and parser in one: `next` is the lookahead, evaluated as it is parsed.
struct Parser<'a> {
    text: &'a str,
    pos: usize,
    next: Token<'a>,
    /// Where `next` starts (1-based character column in the messages).
    next_at: usize,
    depth: usize,
}

type Parsed = Result<f64, String>;

impl<'a> Parser<'a> {
    fn new(text: &'a str) -> Result<Parser<'a>, String> {
        let mut p = Parser {
            text,
            pos: 0,
            next: Token::End,
            next_at: 0,
            depth: 0,
        };
        p.advance()?;
        Ok(p)
    }

    /// Reads the next token into `next`.
    fn advance(&mut self) -> Result<(), String> {
        let b = self.text.as_bytes();
        while self.pos < b.len() && b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        self.next_at = self.pos;
        let Some(&c) = b.get(self.pos) else {
            self.next = Token::End;
            return Ok(());
        };
        let start = self.pos;
        self.next = if c.is_ascii_digit() || c == b'.' {
            Token::Number(self.number()?)
        } else if c.is_ascii_alphabetic() || c == b'_' {
            while self.pos < b.len() && (b[self.pos].is_ascii_alphanumeric() || b[self.pos] == b'_')
            {
                self.pos += 1;
            }
            Token::Name(&self.text[start..self.pos])
        } else if b"+-*/%^(),".contains(&c) {
            self.pos += 1;
            Token::Sym(c)
        } else {
            let ch = self.text[start..].chars().next().unwrap_or('?');
            return Err(format!(
                "unexpected character '{ch}' at column {}",
                start + 1
            ));
        };
        Ok(())
    }

    fn digits(&mut self) -> usize {
        let b = self.text.as_bytes();
        let start = self.pos;
        while self.pos < b.len() && b[self.pos].is_ascii_digit() {
            self.pos += 1;
        }
        self.pos - start
    }

    fn number(&mut self) -> Result<f64, String> {
        let b = self.text.as_bytes();
        let start = self.pos;
        let mut mantissa = self.digits();
        if b.get(self.pos) == Some(&b'.') {
            self.pos += 1;
            mantissa += self.digits();
        }
        if mantissa == 0 {
            return Err(format!(
                "a lone '.' at column {} is not a number",
                start + 1
            ));
        }
        // An exponent only where digits follow: `2e` is the number 2 and the name e.
        if matches!(b.get(self.pos), Some(b'e' | b'E')) {
            let mut i = self.pos + 1;
            if matches!(b.get(i), Some(b'+' | b'-')) {
                i += 1;
            }
            if b.get(i).is_some_and(u8::is_ascii_digit) {
                self.pos = i;
                self.digits();
            }
        }
        let s = &self.text[start..self.pos];
        s.parse::<f64>()
            .map_err(|e| format!("bad number '{s}': {e}"))
    }

    fn expected(&self, what: &str) -> String {
        format!(
            "expected {what} at column {}, found {}",
            self.next_at + 1,
            self.next.describe()
        )
    }

    fn eat(&mut self, sym: u8) -> Result<bool, String> {
        if self.next == Token::Sym(sym) {
            self.advance()?;
            Ok(true)
        } else {
            Ok(false)
        }
    }

    fn sum(&mut self) -> Parsed {
        let mut v = self.term()?;
        loop {
            if self.eat(b'+')? {
                v += self.term()?;
            } else if self.eat(b'-')? {
                v -= self.term()?;
            } else {
                return Ok(v);
            }
        }
    }

    fn term(&mut self) -> Parsed {
        let mut v = self.signed()?;
        loop {
            if self.eat(b'*')? {
                v *= self.signed()?;
            } else if self.eat(b'/')? {
                v /= self.signed()?;
            } else if self.eat(b'%')? {
                v %= self.signed()?;
            } else {
                return Ok(v);
            }
        }
    }

    /// Leading signs (as many as written, counted rather than recursed), then `inner`.
    fn with_signs(&mut self, inner: fn(&mut Self) -> Parsed) -> Parsed {
        let mut negative = false;
        loop {
            if self.eat(b'-')? {
                negative = !negative;
            } else if !self.eat(b'+')? {
                break;
            }
        }
        let v = inner(self)?;
        Ok(if negative { -v } else { v })
    }

    fn signed(&mut self) -> Parsed {
        self.with_signs(Self::power)
    }

    fn power(&mut self) -> Parsed {
        let base = self.atom()?;
        if !self.eat(b'^')? {
            return Ok(base);
        }
        let exponent = self.with_signs(Self::atom)?;
        if self.next == Token::Sym(b'^') {
            return Err(
                "a chained power a^b^c is ambiguous (TAS-Paths reads it as (a^b)^c): \
                        write the parentheses"
                    .into(),
            );
        }
        Ok(base.powf(exponent))
    }

    fn atom(&mut self) -> Parsed {
        match self.next {
            Token::Number(v) => {
                self.advance()?;
                Ok(v)
            }
            Token::Sym(b'(') => {
                self.advance()?;
                let v = self.nested(Self::sum)?;
                self.close()?;
                Ok(v)
            }
            Token::Name(name) => {
                self.advance()?;
                if self.eat(b'(')? {
                    let args = self.nested(Self::arguments)?;
                    call(name, &args)
                } else {
                    constant(name).ok_or_else(|| format!("unknown name '{name}'"))
                }
            }
            _ => Err(self.expected("a number, a name or '('")),
        }
    }

    /// Arguments after the `(` of a call, through the `)`.
    fn arguments(&mut self) -> Result<Vec<f64>, String> {
        let mut args = Vec::new();
        if self.eat(b')')? {
            return Ok(args);
        }
        loop {
            args.push(self.sum()?);
            if !self.eat(b',')? {
                self.close()?;
                return Ok(args);
            }
        }
    }

    fn close(&mut self) -> Result<(), String> {
        if self.eat(b')')? {
            Ok(())
        } else {
            Err(self.expected("')'"))
        }
    }

    fn nested<T>(&mut self, inner: fn(&mut Self) -> Result<T, String>) -> Result<T, String> {
        if self.depth >= MAX_DEPTH {
            return Err(format!("nested deeper than {MAX_DEPTH} levels"));
        }
        self.depth += 1;
        let v = inner(self);
        self.depth -= 1;
        v
    }
}

fn constant(name: &str) -> Option<f64> {
    match name {
        "pi" => Some(consts::PI),
        "e" => Some(consts::E),
        _ => None,
    }
}

fn unary(name: &str) -> Option<fn(f64) -> f64> {
    Some(match name {
        "sqrt" => f64::sqrt,
        "cbrt" => f64::cbrt,
        "exp" => f64::exp,
        "ln" | "log" => f64::ln,
        "log2" => f64::log2,
        "log10" => f64::log10,
        "abs" => f64::abs,
        "signum" => f64::signum,
        "sin" => f64::sin,
        "cos" => f64::cos,
        "tan" => f64::tan,
        "asin" => f64::asin,
        "acos" => f64::acos,
        "atan" => f64::atan,
        "sinh" => f64::sinh,
        "cosh" => f64::cosh,
        "tanh" => f64::tanh,
        "asinh" => f64::asinh,
        "acosh" => f64::acosh,
        "atanh" => f64::atanh,
        "floor" => f64::floor,
        "ceil" => f64::ceil,
        "round" => f64::round,
        _ => return None,
    })
}

fn binary(name: &str) -> Option<fn(f64, f64) -> f64> {
    Some(match name {
        "atan2" => f64::atan2,
        "pow" => f64::powf,
        "mod" => |x, y| x % y,
        _ => return None,
    })
}

fn call(name: &str, args: &[f64]) -> Parsed {
    let arity = |n: usize| {
        let s = if n == 1 { "" } else { "s" };
        format!("{name}() takes {n} argument{s}, got {}", args.len())
    };
    if let Some(f) = unary(name) {
        match args {
            [x] => Ok(f(*x)),
            _ => Err(arity(1)),
        }
    } else if let Some(f) = binary(name) {
        match args {
            [x, y] => Ok(f(*x, *y)),
            _ => Err(arity(2)),
        }
    } else if name == "max" || name == "min" {
        let pick = if name == "max" { f64::max } else { f64::min };
        let (first, rest) = args
            .split_first()
            .ok_or_else(|| format!("{name}() takes at least one argument"))?;
        Ok(rest.iter().copied().fold(*first, pick))
    } else {
        Err(format!("unknown function '{name}'"))
    }
}

/// Evaluates one expression. The error is a short human description.
pub(crate) fn eval(expr: &str) -> Result<f64, String> {
    let e = expr.trim();
    if e.is_empty() {
        return Err("empty value".into());
    }
    let mut p = Parser::new(e)?;
    let v = p.sum()?;
    if p.next != Token::End {
        return Err(p.expected("an operator"));
    }
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("evaluates to {v}"))
    }
}

#[cfg(test)]
#[path = "arith_tests.rs"]
mod tests;
