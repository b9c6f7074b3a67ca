//! Values in TAS-Paths files: variable substitution (plain text, longer names first),
//! arithmetic expressions (our own parser, [`super::arith`]) and vectors of expressions.

pub(crate) use super::arith::eval;

/// Substitutes every variable by its text, longer names first (ties by name), each over the
/// result of the previous ones: plain text, not token-aware, as TAS-Paths does. Warns once
/// for every pair of names where one contains the other.
pub(crate) struct Substitution {
    vars: Vec<(String, String)>,
}

impl Substitution {
    pub fn new(mut vars: Vec<(String, String)>) -> Substitution {
        vars.retain(|(k, _)| !k.is_empty());
        vars.sort_by(|a, b| b.0.len().cmp(&a.0.len()).then_with(|| a.0.cmp(&b.0)));
        vars.dedup_by(|later, earlier| {
            if later.0 == earlier.0 {
                tracing::warn!(
                    "TAS-Paths variable '{}' is defined twice; using the first definition",
                    earlier.0
                );
                true
            } else {
                false
            }
        });
        for (i, (long, _)) in vars.iter().enumerate() {
            for (short, _) in &vars[i + 1..] {
                if long.contains(short.as_str()) {
                    tracing::warn!(
                        "TAS-Paths variable '{short}' is contained in variable '{long}': \
                         '{long}' is replaced first"
                    );
                }
            }
        }
        Substitution { vars }
    }

    pub fn apply(&self, text: &str) -> String {
        let mut s = text.to_string();
        for (name, value) in &self.vars {
            if s.contains(name.as_str()) {
                s = s.replace(name.as_str(), value);
            }
        }
        s
    }

    pub fn is_empty(&self) -> bool {
        self.vars.is_empty()
    }
}

/// Splits a vector on blanks, tabs, commas and semicolons outside parentheses (so
/// `atan2(1,2)` stays one component; on anything TAS-Paths accepts this is its plain split).
pub(crate) fn split_vector(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut depth: i32 = 0;
    let mut start = None;
    for (i, ch) in text.char_indices() {
        let sep = depth <= 0 && (ch.is_whitespace() || ch == ',' || ch == ';');
        if sep {
            if let Some(s) = start.take() {
                out.push(&text[s..i]);
            }
            continue;
        }
        match ch {
            '(' => depth += 1,
            ')' => depth -= 1,
            _ => {}
        }
        if start.is_none() {
            start = Some(i);
        }
    }
    if let Some(s) = start {
        out.push(&text[s..]);
    }
    out
}

/// Evaluates a vector of up to `N` components; missing ones are 0. Returns the values and the
/// number of components given (extra components beyond `N` are evaluated, then dropped).
pub(crate) fn eval_vector<const N: usize>(text: &str) -> Result<([f64; N], usize), String> {
    let mut v = [0.0; N];
    let parts = split_vector(text);
    for (i, tok) in parts.iter().enumerate() {
        let x = eval(tok).map_err(|e| format!("component {} '{tok}': {e}", i + 1))?;
        if i < N {
            v[i] = x;
        }
    }
    Ok((v, parts.len()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn close(expr: &str, want: f64) {
        let got = eval(expr).unwrap_or_else(|e| panic!("{expr}: {e}"));
        assert!((got - want).abs() < 1e-12, "{expr} = {got}, want {want}");
    }

    #[test]
    fn operators() {
        close("1+2", 3.0);
        close("5-7", -2.0);
        close("2*3.5", 7.0);
        close("1/4", 0.25);
        close("20/2", 10.0);
        close("7%3", 1.0);
        close("-7.5%2", -1.5);
        close("2^10", 1024.0);
        close("(2^3)^2", 64.0);
        close("2^(3^2)", 512.0);
        close("-2^2", -4.0);
        close("2^-1*4", 2.0);
        close("2^2*2^3", 32.0);
        close("7%3*2", 2.0);
        close("2*7%4*3", 6.0);
        close("8/4/2", 1.0);
        close("3-2-1", 0.0);
        close("+3", 3.0);
        close("-(-(1))", 1.0);
        close("--1", 1.0);
        close("2*-3", -6.0);
        close("(1+2)*(3-1)/4", 1.5);
        close("1+2*3-4/2", 5.0);
        close("2.689+0.85*0.5", 3.114);
        close(".5+1.", 1.5);
        close("1e-3*2", 0.002);
        close(" 1 + 1 ", 2.0);
    }

    #[test]
    fn constants_and_functions() {
        close("pi", PI);
        close("2*pi", 2.0 * PI);
        close("sqrt(16)", 4.0);
        close("sin(pi/2)", 1.0);
        close("cos(pi)", -1.0);
        close("tan(pi/4)", 1.0);
        close("asin(1)", PI / 2.0);
        close("acos(0)", PI / 2.0);
        close("atan(1)", PI / 4.0);
        close("atan2(1,-1)", 0.75 * PI);
        close("atan2(-1, 0)", -PI / 2.0);
        close("exp(1)", std::f64::consts::E);
        close("log(exp(2))", 2.0);
        close("ln(e)", 1.0);
        close("log10(1000)", 3.0);
        close("abs(-3.25)", 3.25);
        close("pow(2,10)", 1024.0);
        close("pow(9, 0.5)", 3.0);
        close("sqrt(pow(3,2)+pow(4,2))", 5.0);
    }

    #[test]
    fn bad_expressions() {
        for bad in [
            "",
            "1+",
            "2*(3",
            "foo",
            "nofunc(1)",
            "1 2",
            "sqrt(-1)",
            "1/0",
            "*",
            "2^3^2",
            "2^-(1) ^ 2",
            "2^sqrt(4)^2",
            "2^1e-3^2",
        ] {
            assert!(eval(bad).is_err(), "'{bad}' should fail");
        }
        assert!(eval("foo").unwrap_err().contains("foo"));
    }

    #[test]
    fn vectors() {
        let (v, n) = eval_vector::<3>(" 1 -2\t3 ").unwrap();
        assert_eq!((v, n), ([1.0, -2.0, 3.0], 3));
        let (v, n) = eval_vector::<3>("1,2;3").unwrap();
        assert_eq!((v, n), ([1.0, 2.0, 3.0], 3));
        let (v, n) = eval_vector::<3>("10/2 -20/2").unwrap();
        assert_eq!((v, n), ([5.0, -10.0, 0.0], 2));
        let (v, n) = eval_vector::<3>("").unwrap();
        assert_eq!((v, n), ([0.0; 3], 0));
        let (v, n) = eval_vector::<2>("-5 -8 0").unwrap();
        assert_eq!((v, n), ([-5.0, -8.0], 3));
        let (v, _) = eval_vector::<2>("atan2(1,1) pow(2, 3)").unwrap();
        assert!((v[0] - PI / 4.0).abs() < 1e-12 && v[1] == 8.0);
        assert!(eval_vector::<3>("1 2*")
            .unwrap_err()
            .contains("component 2"));
    }

    #[test]
    fn substitution_longest_first() {
        let s = Substitution::new(vec![
            ("a".into(), "2".into()),
            ("ab".into(), "10".into()),
            ("abc".into(), "a+1".into()),
        ]);
        // `abc` first, its text then sees `a`; `ab` before `a`.
        assert_eq!(s.apply("abc ab a"), "2+1 10 2");
        assert_eq!(s.apply("-a/ab"), "-2/10");
        // Plain text: inside other words too.
        assert_eq!(s.apply("bab"), "b10");
        let empty = Substitution::new(vec![]);
        assert!(empty.is_empty());
        assert_eq!(empty.apply("x"), "x");
    }
}
