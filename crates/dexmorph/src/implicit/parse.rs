//! The expression language of implicit solids, parsed by precedence climbing (Pratt).
//!
//! Grammar: numbers (`2`, `0.5`, `.5`, `1e-3`), the variables `x y z`, the constants `pi`
//! and `e`, binary `+ - * / ^` (`^` binds tightest and to the right, so `-x^2` is
//! `-(x^2)` and `2^3^2` is `2^9`), unary `-` and `+`, parentheses, and the functions
//! `sqrt abs sin cos tan exp log floor` (one argument), `min max` (two or more) and
//! `mod(a, b)` (`a - b floor(a / b)`, the sign of `b`). `a ^ n` for a constant integer `n`
//! (after folding, `|n| <= 1024`) is the integer power, for any sign of `a`; any other
//! exponent is `exp(b log(a))`, defined for `a >= 0`. Names are case-sensitive.
//!
//! An error is one line naming the expression, the 1-based column (in characters) where it
//! was found and what was expected there.

use super::tape::{Binary, Builder, Tape, Unary};
use crate::error::{Error, Result};

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Number(f64),
    Name(String),
    Symbol(char),
    End,
}

/// A token and its 1-based column.
#[derive(Debug, Clone, PartialEq)]
struct Located {
    token: Token,
    column: usize,
}

/// Parses `text` into a tape of `x, y, z`.
pub(crate) fn parse_expression(text: &str) -> Result<Tape> {
    let fail = |column: usize, msg: String| {
        Error::InvalidParameter(format!("expression '{text}': column {column}: {msg}"))
    };
    let tokens = tokenize(text).map_err(|(c, m)| fail(c, m))?;
    let mut parser = Parser { tokens, at: 0, builder: Builder::new() };
    let root = parser.expression(0).map_err(|(c, m)| fail(c, m))?;
    let next = parser.peek();
    if next.token != Token::End {
        let what = describe(&next.token);
        return Err(fail(next.column, format!("expected an operator, found {what}")));
    }
    Ok(parser.builder.finish(root))
}

type Failure = (usize, String);

fn tokenize(text: &str) -> std::result::Result<Vec<Located>, Failure> {
    let chars: Vec<char> = text.chars().collect();
    let mut tokens = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let column = i + 1;
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit()
            || (c == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit))
        {
            let start = i;
            while i < chars.len() && chars[i].is_ascii_digit() {
                i += 1;
            }
            if i < chars.len() && chars[i] == '.' {
                i += 1;
                while i < chars.len() && chars[i].is_ascii_digit() {
                    i += 1;
                }
            }
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let sign = usize::from(matches!(chars.get(i + 1), Some('+' | '-')));
                if chars.get(i + 1 + sign).is_some_and(char::is_ascii_digit) {
                    i += 1 + sign;
                    while i < chars.len() && chars[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let s: String = chars[start..i].iter().collect();
            let v: f64 = s.parse().map_err(|_| (column, format!("'{s}' is not a number")))?;
            if !v.is_finite() {
                return Err((column, format!("'{s}' is not a finite number")));
            }
            tokens.push(Located { token: Token::Number(v), column });
        } else if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            tokens.push(Located { token: Token::Name(chars[start..i].iter().collect()), column });
        } else if "+-*/^(),".contains(c) {
            tokens.push(Located { token: Token::Symbol(c), column });
            i += 1;
        } else {
            return Err((column, format!("unexpected character '{c}'")));
        }
    }
    tokens.push(Located { token: Token::End, column: chars.len() + 1 });
    Ok(tokens)
}

fn describe(t: &Token) -> String {
    match t {
        Token::Number(v) => format!("the number {v}"),
        Token::Name(n) => format!("'{n}'"),
        Token::Symbol(c) => format!("'{c}'"),
        Token::End => "the end".into(),
    }
}

struct Parser {
    tokens: Vec<Located>,
    at: usize,
    builder: Builder,
}

/// Binding powers: `+ -` 1, `* /` 3, unary minus 5, `^` 7 (right-associative).
fn infix_power(c: char) -> Option<(u8, u8)> {
    match c {
        '+' | '-' => Some((1, 2)),
        '*' | '/' => Some((3, 4)),
        '^' => Some((8, 7)),
        _ => None,
    }
}

const UNARY_POWER: u8 = 5;

impl Parser {
    fn peek(&self) -> Located {
        self.tokens[self.at].clone()
    }

    fn next(&mut self) -> Located {
        let t = self.peek();
        if t.token != Token::End {
            self.at += 1;
        }
        t
    }

    fn expect(&mut self, c: char) -> std::result::Result<(), Failure> {
        let t = self.next();
        if t.token == Token::Symbol(c) {
            Ok(())
        } else {
            Err((t.column, format!("expected '{c}', found {}", describe(&t.token))))
        }
    }

    fn expression(&mut self, min_power: u8) -> std::result::Result<u32, Failure> {
        let mut lhs = self.operand()?;
        loop {
            let t = self.peek();
            let Token::Symbol(c) = t.token else { break };
            let Some((left, right)) = infix_power(c) else { break };
            if left < min_power {
                break;
            }
            self.next();
            let rhs = self.expression(right)?;
            lhs = self.combine(c, lhs, rhs);
        }
        Ok(lhs)
    }

    fn combine(&mut self, c: char, a: u32, b: u32) -> u32 {
        let bl = &mut self.builder;
        match c {
            '+' => bl.add(a, b),
            '-' => bl.sub(a, b),
            '*' => bl.mul(a, b),
            '/' => bl.binary(Binary::Div, a, b),
            _ => power(bl, a, b),
        }
    }

    fn operand(&mut self) -> std::result::Result<u32, Failure> {
        let t = self.next();
        match t.token {
            Token::Number(v) => Ok(self.builder.constant(v)),
            Token::Symbol('-') => {
                let a = self.expression(UNARY_POWER)?;
                Ok(self.builder.unary(Unary::Neg, a))
            }
            Token::Symbol('+') => self.expression(UNARY_POWER),
            Token::Symbol('(') => {
                let a = self.expression(0)?;
                self.expect(')')?;
                Ok(a)
            }
            Token::Name(name) => {
                if self.peek().token == Token::Symbol('(') {
                    self.call(&name, t.column)
                } else {
                    match name.as_str() {
                        "x" => Ok(self.builder.var(0)),
                        "y" => Ok(self.builder.var(1)),
                        "z" => Ok(self.builder.var(2)),
                        "pi" => Ok(self.builder.constant(std::f64::consts::PI)),
                        "e" => Ok(self.builder.constant(std::f64::consts::E)),
                        _ if function(&name).is_some() => {
                            Err((self.peek().column, format!("expected '(' after '{name}'")))
                        }
                        _ => Err((
                            t.column,
                            format!(
                                "unknown name '{name}' (variables are x, y, z; constants pi, e)"
                            ),
                        )),
                    }
                }
            }
            other => Err((t.column, format!("expected an operand, found {}", describe(&other)))),
        }
    }

    fn call(&mut self, name: &str, column: usize) -> std::result::Result<u32, Failure> {
        let Some((f, min, max)) = function(name) else {
            return Err((column, format!("unknown function '{name}'")));
        };
        self.expect('(')?;
        let mut args = vec![self.expression(0)?];
        while self.peek().token == Token::Symbol(',') {
            self.next();
            args.push(self.expression(0)?);
        }
        let close = self.peek();
        if close.token != Token::Symbol(')') {
            return Err((
                close.column,
                format!("expected ',' or ')', found {}", describe(&close.token)),
            ));
        }
        self.next();
        if args.len() < min || args.len() > max {
            let takes = match (min, max) {
                (1, 1) => "one argument".to_string(),
                (2, 2) => "two arguments".to_string(),
                _ => format!("at least {min} arguments"),
            };
            return Err((column, format!("'{name}' takes {takes}, given {}", args.len())));
        }
        let bl = &mut self.builder;
        Ok(match f {
            Function::Unary(u) => bl.unary(u, args[0]),
            Function::Fold(b) => args[1..].iter().fold(args[0], |acc, &a| bl.binary(b, acc, a)),
            Function::Mod => {
                let (a, b) = (args[0], args[1]);
                let q = bl.binary(Binary::Div, a, b);
                let k = bl.unary(Unary::Floor, q);
                let m = bl.mul(b, k);
                bl.sub(a, m)
            }
        })
    }
}

enum Function {
    Unary(Unary),
    Fold(Binary),
    Mod,
}

/// The function of a name, with its least and greatest argument counts.
fn function(name: &str) -> Option<(Function, usize, usize)> {
    let unary = |u| Some((Function::Unary(u), 1, 1));
    match name {
        "sqrt" => unary(Unary::Sqrt),
        "abs" => unary(Unary::Abs),
        "sin" => unary(Unary::Sin),
        "cos" => unary(Unary::Cos),
        "tan" => unary(Unary::Tan),
        "exp" => unary(Unary::Exp),
        "log" => unary(Unary::Log),
        "floor" => unary(Unary::Floor),
        "min" => Some((Function::Fold(Binary::Min), 2, usize::MAX)),
        "max" => Some((Function::Fold(Binary::Max), 2, usize::MAX)),
        "mod" => Some((Function::Mod, 2, 2)),
        _ => None,
    }
}

/// `a ^ b`: the integer power for a constant integer `b`, else `exp(b log a)`.
fn power(bl: &mut Builder, a: u32, b: u32) -> u32 {
    if let super::tape::Op::Const(bits) = bl.op(b) {
        let n = f64::from_bits(bits);
        if n == n.round() && n.abs() <= 1024.0 {
            return bl.powi(a, n as i32);
        }
    }
    let l = bl.unary(Unary::Log, a);
    let p = bl.mul(b, l);
    bl.unary(Unary::Exp, p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(text: &str, p: [f64; 3]) -> f64 {
        parse_expression(text).unwrap().eval(p)
    }

    fn error(text: &str) -> String {
        parse_expression(text).unwrap_err().to_string()
    }

    #[test]
    fn precedence_associativity_and_functions() {
        let p = [2.0, 3.0, 0.5];
        assert_eq!(eval("x + y * z", p), 3.5);
        assert_eq!(eval("-x^2", p), -4.0);
        assert_eq!(eval("2^3^2", p), 512.0);
        assert_eq!(eval("x - y - z", p), -1.5);
        assert_eq!(eval("x / y / z", p), 2.0 / 3.0 / 0.5);
        assert_eq!(eval("(-x)^3 + x^-1", p), -8.0 + 0.5);
        assert_eq!(eval("min(x, y, z) + max(x, y)", p), 3.5);
        assert_eq!(eval("mod(-x, y)", p), 1.0);
        assert_eq!(eval("1e-3 * 2E+2 + .5", p), 0.7);
        assert_eq!(eval("sqrt(abs(-x*x)) + floor(z) + log(e) + exp(0)", p), 4.0);
        assert_eq!(eval("sin(pi/2) + cos(0) + tan(0)", p), 2.0);
        assert!((eval("x^z", p) - 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(eval("+x", p), 2.0);
    }

    #[test]
    fn errors_name_their_column() {
        assert_eq!(
            error("x^2 +* y"),
            "invalid parameter: expression 'x^2 +* y': column 6: expected an operand, found '*'"
        );
        assert!(error("x +").contains("column 4: expected an operand, found the end"));
        assert!(error("sin(x").contains("column 6: expected ',' or ')'"));
        assert!(error("foo(x)").contains("column 1: unknown function 'foo'"));
        assert!(error("x + w").contains("column 5: unknown name 'w'"));
        assert!(error("min(x)").contains("column 1: 'min' takes at least 2 arguments, given 1"));
        assert!(error("mod(x, y, z)").contains("'mod' takes two arguments"));
        assert!(error("x y").contains("column 3: expected an operator, found 'y'"));
        assert!(error("x # y").contains("column 3: unexpected character '#'"));
        assert!(error("2e").contains("column 2: expected an operator, found 'e'"));
        assert!(error("(x").contains("column 3: expected ')'"));
        assert!(error("sin + 1").contains("column 5: expected '(' after 'sin'"));
        assert!(error("1e999").contains("column 1: '1e999' is not a finite number"));
    }
}
