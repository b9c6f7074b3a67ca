//! The parser against an oracle: random expression trees, evaluated directly with the same
//! f64 operations (the oracle), then written out as text with only the parentheses the
//! documented precedences need (plus random redundant ones, blanks and number spellings) and
//! read back. A parser that groups anything differently from the grammar in the module doc
//! gives a different number. The named cases around it pin the messages and the refusals.
//! (The examples that must read as under meval are the unchanged tests in `expr.rs`.)

use super::*;
use proptest::prelude::*;

#[derive(Clone, Debug)]
enum Tree {
    Num(f64),
    Const(&'static str),
    Neg(Box<Tree>),
    Bin(u8, Box<Tree>, Box<Tree>),
    Call(&'static str, Vec<Tree>),
}

const UNARY: [&str; 8] = [
    "sin", "cos", "atan", "abs", "exp", "floor", "round", "signum",
];
const BINARY: [&str; 3] = ["atan2", "pow", "mod"];

impl Tree {
    /// The oracle: the tree's value by direct recursion, with the operations the grammar names.
    fn value(&self) -> f64 {
        match self {
            Tree::Num(v) => *v,
            Tree::Const(c) => constant(c).unwrap(),
            Tree::Neg(t) => -t.value(),
            Tree::Bin(op, l, r) => {
                let (l, r) = (l.value(), r.value());
                match op {
                    b'+' => l + r,
                    b'-' => l - r,
                    b'*' => l * r,
                    b'/' => l / r,
                    b'%' => l % r,
                    b'^' => l.powf(r),
                    _ => unreachable!(),
                }
            }
            Tree::Call(f, args) => {
                let a: Vec<f64> = args.iter().map(Tree::value).collect();
                match *f {
                    "max" => a[1..].iter().copied().fold(a[0], f64::max),
                    "min" => a[1..].iter().copied().fold(a[0], f64::min),
                    f if a.len() == 1 => unary(f).unwrap()(a[0]),
                    f => binary(f).unwrap()(a[0], a[1]),
                }
            }
        }
    }

    /// Binding level: 1 sum, 2 term, 3 signed, 4 power, 5 atom.
    fn level(&self) -> u8 {
        match self {
            Tree::Bin(b'+' | b'-', ..) => 1,
            Tree::Bin(b'^', ..) => 4,
            Tree::Bin(..) => 2,
            Tree::Neg(_) => 3,
            _ => 5,
        }
    }

    /// A written form; `noise` picks redundant parentheses, blanks and number spellings.
    fn render(&self, noise: &mut impl Iterator<Item = u8>) -> String {
        let text = match self {
            Tree::Num(v) => match pick(noise) % 4 {
                0 => format!("{v:e}"),
                1 if *v > 0.0 && *v < 1.0 => format!("{v}").trim_start_matches('0').to_string(),
                _ => format!("{v}"),
            },
            Tree::Const(c) => c.to_string(),
            Tree::Neg(t) => format!("-{}", t.operand(3, noise)),
            Tree::Bin(b'^', l, r) => {
                let exponent = match &**r {
                    Tree::Neg(t) if t.level() == 5 => format!("-{}", t.render(noise)),
                    other => other.operand(5, noise),
                };
                format!("{}^{exponent}", l.operand(5, noise))
            }
            Tree::Bin(op, l, r) => {
                let lv = self.level();
                let gap = if pick(noise).is_multiple_of(3) {
                    " "
                } else {
                    ""
                };
                let (l, r) = (l.operand(lv, noise), r.operand(lv + 1, noise));
                format!("{l}{gap}{}{gap}{r}", *op as char)
            }
            Tree::Call(f, args) => {
                let a: Vec<String> = args.iter().map(|t| t.render(noise)).collect();
                format!("{f}({})", a.join(", "))
            }
        };
        if pick(noise).is_multiple_of(7) {
            format!("({text})")
        } else {
            text
        }
    }

    /// Written as an operand that needs binding level `need`: parenthesised when looser.
    fn operand(&self, need: u8, noise: &mut impl Iterator<Item = u8>) -> String {
        let text = self.render(noise);
        if self.level() < need {
            format!("({text})")
        } else {
            text
        }
    }
}

fn pick(noise: &mut impl Iterator<Item = u8>) -> u8 {
    noise.next().unwrap_or(0)
}

fn tree() -> impl Strategy<Value = Tree> {
    let leaf = prop_oneof![
        (0u32..200).prop_map(|n| Tree::Num(f64::from(n))),
        (1u32..64).prop_map(|n| Tree::Num(f64::from(n) / 16.0)),
        prop_oneof![Just("pi"), Just("e")].prop_map(Tree::Const),
    ];
    leaf.prop_recursive(5, 40, 3, |inner| {
        prop_oneof![
            inner.clone().prop_map(|t| Tree::Neg(Box::new(t))),
            (
                prop::sample::select(b"+-*/%^".to_vec()),
                inner.clone(),
                inner.clone()
            )
                .prop_map(|(op, l, r)| Tree::Bin(op, Box::new(l), Box::new(r))),
            (prop::sample::select(UNARY.to_vec()), inner.clone())
                .prop_map(|(f, t)| Tree::Call(f, vec![t])),
            (
                prop::sample::select(BINARY.to_vec()),
                inner.clone(),
                inner.clone()
            )
                .prop_map(|(f, a, b)| Tree::Call(f, vec![a, b])),
            (
                prop_oneof![Just("max"), Just("min")],
                prop::collection::vec(inner, 1..4)
            )
                .prop_map(|(f, a)| Tree::Call(f, a)),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Text written with the documented precedences reads back as the oracle's number
    /// (bit for bit: the same operations in the same order), or is refused exactly when the
    /// oracle's number is not finite.
    #[test]
    fn reads_as_the_tree_it_was_written_from(t in tree(), noise in prop::collection::vec(any::<u8>(), 256)) {
        let text = t.render(&mut noise.into_iter().cycle());
        let want = t.value();
        match eval(&text) {
            Ok(got) => prop_assert!(
                got.to_bits() == want.to_bits(),
                "{text}: got {got}, oracle {want}"
            ),
            Err(e) => prop_assert!(!want.is_finite(), "{text}: refused ({e}), oracle {want}"),
        }
    }

    /// An unparenthesised chain of powers is always refused, whatever the operands.
    #[test]
    fn chained_powers_are_refused(a in tree(), b in tree(), c in tree()) {
        let mut quiet = std::iter::repeat(1u8);
        let text = format!(
            "{}^{}^{}",
            a.operand(5, &mut quiet), b.operand(5, &mut quiet), c.operand(5, &mut quiet)
        );
        let e = eval(&text).unwrap_err();
        prop_assert!(e.contains("chained power"), "{text}: {e}");
    }

    /// Fuzz: any string of the grammar's characters is read or refused, never a panic, and
    /// what is read is finite.
    #[test]
    fn any_text_is_read_or_refused(s in "[0-9a-z.+*/%^(), eE-]{0,40}") {
        if let Ok(v) = eval(&s) {
            prop_assert!(v.is_finite(), "{s} = {v}");
        }
    }
}

#[test]
fn messages_say_what_and_where() {
    let cases = [
        ("foo", "unknown name 'foo'"),
        ("sin", "unknown name 'sin'"),
        ("erf(1)", "unknown function 'erf'"),
        ("atan2(1)", "atan2() takes 2 arguments, got 1"),
        ("sqrt(1, 2)", "sqrt() takes 1 argument, got 2"),
        ("max()", "max() takes at least one argument"),
        (
            "1 2",
            "expected an operator at column 3, found the number 2",
        ),
        ("2*(3", "expected ')' at column 5, found the end"),
        (
            "1+",
            "expected a number, a name or '(' at column 3, found the end",
        ),
        ("1+.", "a lone '.' at column 3"),
        ("2 # 3", "unexpected character '#' at column 3"),
        ("1/0", "evaluates to inf"),
        ("2e", "expected an operator at column 2, found the name 'e'"),
    ];
    for (text, want) in cases {
        let e = eval(text).unwrap_err();
        assert!(e.contains(want), "'{text}': {e}");
    }
}

#[test]
fn tas_paths_forms() {
    // The spellings TAS-Paths' number lexer takes, and its functions beyond meval's.
    assert_eq!(eval("1.").unwrap(), 1.0);
    assert_eq!(eval(".25e1").unwrap(), 2.5);
    assert_eq!(eval("1E+2").unwrap(), 100.0);
    assert_eq!(eval("2e-1").unwrap(), 0.2);
    assert_eq!(eval("cbrt(27)").unwrap(), 3.0);
    assert_eq!(eval("mod(7.5, 2)").unwrap(), 1.5);
    assert_eq!(eval("-mod(7.5, 2)").unwrap(), -1.5);
    assert_eq!(eval("max(1, 3, 2) - min(4, -1)").unwrap(), 4.0);
    assert_eq!(eval("2*e").unwrap(), 2.0 * consts::E);
    // A sign binds looser than ^ also in the exponent's base: -2^2 = -4, 2^-2 = 0.25.
    assert_eq!(eval("-2^2").unwrap(), -4.0);
    assert_eq!(eval("2^-2").unwrap(), 0.25);
    assert_eq!(eval("(-2)^2").unwrap(), 4.0);
    // Many signs are counted, not recursed into.
    let signs = "-".repeat(10_001);
    assert_eq!(eval(&format!("{signs}1")).unwrap(), -1.0);
}

#[test]
fn nesting_is_bounded() {
    let ok = format!("{}1{}", "(".repeat(MAX_DEPTH), ")".repeat(MAX_DEPTH));
    assert_eq!(eval(&ok).unwrap(), 1.0);
    let deep = format!(
        "{}1{}",
        "(".repeat(MAX_DEPTH + 1),
        ")".repeat(MAX_DEPTH + 1)
    );
    assert!(eval(&deep).unwrap_err().contains("nested deeper"));
    let calls = format!("{}1{}", "abs(".repeat(100_000), ")".repeat(100_000));
    assert!(eval(&calls).unwrap_err().contains("nested deeper"));
}
