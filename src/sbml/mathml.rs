//! MathML content (the subset SBML Level 3 Version 2 allows) to [`Expr<Name>`].
//!
//! Calls of function definitions are inlined here: the lambda's body is read again with its
//! bound variables standing for the call's argument trees, so no call reaches the flat system.
//! Operators SBML has but the IR does not are rewritten in terms of those it has or of the
//! elementary functions of [`UnOp`]: `sec x = 1 / cos x` (and `csc`, `cot`, `sech`, `csch`,
//! `coth`), `arcsec x = acos(1 / x)` (and `arccsc`, `arccot`, `arcsech`, `arccsch`, `arccoth`),
//! `root(n, x) = x^(1/n)` (`sqrt` for n = 2), `log(b, x) = ln x / ln b` (`log10` for b = 10),
//! `quotient(a, b) = trunc(a / b)`, `implies(a, b) = not a or b`, `xor(a, b) = if a {not b}
//! else {b}`, n-ary operators as left folds and chained comparisons as conjunctions.

use super::error::{Element, Location, Result, SbmlError};
use super::expr::{BinOp, Expr, Name, Ty, UnOp};
use roxmltree::{Document, Node};
use std::collections::HashMap;

pub const MATHML_NS: &str = "http://www.w3.org/1998/Math/MathML";
const TIME_URL: &str = "http://www.sbml.org/sbml/symbols/time";
const AVOGADRO_URL: &str = "http://www.sbml.org/sbml/symbols/avogadro";
const DELAY_URL: &str = "http://www.sbml.org/sbml/symbols/delay";
const RATE_OF_URL: &str = "http://www.sbml.org/sbml/symbols/rateOf";
/// The value SBML Level 3 fixes for the `avogadro` csymbol.
pub const AVOGADRO: f64 = 6.022_141_79e23;

/// Where a node stands in the text.
pub fn location(doc: &Document, node: Node) -> Location {
    let offset = node.range().start;
    let pos = doc.text_pos_at(offset);
    Location {
        line: pos.row,
        col: pos.col,
        offset,
    }
}

/// A function definition: its bound variables and body (the `lambda`'s last child).
struct Function<'a, 'input> {
    params: Vec<String>,
    body: Node<'a, 'input>,
}

/// Reads the `<math>` elements of one document, with its function definitions at hand.
pub struct MathReader<'a, 'input> {
    doc: &'a Document<'input>,
    functions: HashMap<String, Function<'a, 'input>>,
}

/// What a body being read may refer to: outside any lambda, any SBML id; inside one, only its
/// bound variables, which stand for the trees of the call's arguments.
struct Scope<'s> {
    bound: Option<&'s HashMap<String, Expr<Name>>>,
    /// The functions being inlined, innermost last (a recursive definition is an error).
    calls: &'s [&'s str],
}

impl<'a, 'input> MathReader<'a, 'input> {
    pub fn new(doc: &'a Document<'input>) -> Self {
        Self {
            doc,
            functions: HashMap::new(),
        }
    }

    fn at(&self, node: Node) -> Location {
        location(self.doc, node)
    }

    fn malformed(&self, owner: &Element, node: Node, message: impl Into<String>) -> SbmlError {
        SbmlError::MathMl {
            element: owner.clone(),
            message: message.into(),
            at: self.at(node),
        }
    }

    /// Registers a `<functionDefinition>`'s bound variables and body.
    pub fn define(&mut self, owner: &Element, id: &str, math: Node<'a, 'input>) -> Result<()> {
        let lambda = self
            .single_child(owner, math)
            .and_then(|n| self.unwrap_semantics(owner, n))?;
        if lambda.tag_name().name() != "lambda" {
            return Err(self.malformed(
                owner,
                lambda,
                "a function definition's math is a <lambda>",
            ));
        }
        let children: Vec<Node> = lambda.children().filter(Node::is_element).collect();
        let Some((&body, bvars)) = children.split_last() else {
            return Err(self.malformed(owner, lambda, "<lambda> without a body"));
        };
        let mut params = Vec::new();
        for bvar in bvars {
            if bvar.tag_name().name() != "bvar" {
                return Err(self.malformed(
                    owner,
                    *bvar,
                    "<lambda> expects <bvar>s, then the body",
                ));
            }
            let ci = self.single_child(owner, *bvar)?;
            if ci.tag_name().name() != "ci" {
                return Err(self.malformed(owner, ci, "a <bvar> holds one <ci>"));
            }
            params.push(text(ci).trim().to_string());
        }
        self.functions
            .insert(id.to_string(), Function { params, body });
        Ok(())
    }

    /// Reads a registered function's body with its arguments as names, so that a malformed
    /// definition is reported even where no call uses it (call after every `define`).
    pub fn check_function(&self, owner: &Element, id: &str) -> Result<()> {
        let function = &self.functions[id];
        let placeholders: HashMap<String, Expr<Name>> = function
            .params
            .iter()
            .map(|p| {
                let name = Name {
                    id: p.clone(),
                    at: self.at(function.body),
                };
                (p.clone(), Expr::Var(name))
            })
            .collect();
        let calls = [id];
        let scope = Scope {
            bound: Some(&placeholders),
            calls: &calls,
        };
        self.expr(owner, function.body, &scope).map(|_| ())
    }

    /// Whether `id` names a function definition.
    pub fn is_function(&self, id: &str) -> bool {
        self.functions.contains_key(id)
    }

    /// The expression of a `<math>` element (one child, optionally inside `<semantics>`).
    pub fn read(&self, owner: &Element, math: Node) -> Result<Expr<Name>> {
        let top = self
            .single_child(owner, math)
            .and_then(|n| self.unwrap_semantics(owner, n))?;
        let scope = Scope {
            bound: None,
            calls: &[],
        };
        self.expr(owner, top, &scope)
    }

    fn single_child<'n>(
        &self,
        owner: &Element,
        node: Node<'n, 'input>,
    ) -> Result<Node<'n, 'input>> {
        let mut children = node.children().filter(Node::is_element);
        match (children.next(), children.next()) {
            (Some(c), None) => Ok(c),
            (None, _) => Err(self.malformed(
                owner,
                node,
                format!("<{}> is empty", node.tag_name().name()),
            )),
            (Some(_), Some(extra)) => Err(self.malformed(
                owner,
                extra,
                format!(
                    "<{}> holds more than one expression",
                    node.tag_name().name()
                ),
            )),
        }
    }

    fn unwrap_semantics<'n>(
        &self,
        owner: &Element,
        node: Node<'n, 'input>,
    ) -> Result<Node<'n, 'input>> {
        if node.tag_name().name() != "semantics" {
            return Ok(node);
        }
        let first = node.children().find(Node::is_element);
        match first {
            Some(n) if !n.tag_name().name().starts_with("annotation") => {
                self.unwrap_semantics(owner, n)
            }
            _ => Err(self.malformed(owner, node, "<semantics> without an expression")),
        }
    }

    fn expr(&self, owner: &Element, node: Node, scope: &Scope) -> Result<Expr<Name>> {
        if node.tag_name().namespace() != Some(MATHML_NS) {
            return Err(self.malformed(
                owner,
                node,
                format!("<{}> is not a MathML element", node.tag_name().name()),
            ));
        }
        let tag = node.tag_name().name();
        Ok(match tag {
            "cn" => Expr::Num(self.number(owner, node)?),
            "ci" => self.identifier(owner, node, scope)?,
            "csymbol" => self.csymbol(owner, node)?,
            "true" => Expr::Bool(true),
            "false" => Expr::Bool(false),
            "pi" => Expr::Num(std::f64::consts::PI),
            "exponentiale" => Expr::Num(std::f64::consts::E),
            "notanumber" => Expr::Num(f64::NAN),
            "infinity" => Expr::Num(f64::INFINITY),
            "apply" => self.apply(owner, node, scope)?,
            "piecewise" => self.piecewise(owner, node, scope)?,
            "semantics" => {
                let inner = self.unwrap_semantics(owner, node)?;
                self.expr(owner, inner, scope)?
            }
            _ => {
                return Err(self.malformed(owner, node, format!("unknown MathML element <{tag}>")));
            }
        })
    }

    fn identifier(&self, owner: &Element, node: Node, scope: &Scope) -> Result<Expr<Name>> {
        let text = text(node);
        let id = text.trim();
        if id.is_empty() {
            return Err(self.malformed(owner, node, "empty <ci>"));
        }
        match scope.bound {
            Some(bound) => bound.get(id).cloned().ok_or_else(|| {
                self.malformed(
                    owner,
                    node,
                    format!(
                        "'{id}' in the body of function '{}' is not one of its arguments",
                        scope.calls.last().unwrap_or(&"?")
                    ),
                )
            }),
            None => Ok(Expr::Var(Name {
                id: id.to_string(),
                at: self.at(node),
            })),
        }
    }

    fn csymbol(&self, owner: &Element, node: Node) -> Result<Expr<Name>> {
        match node.attribute("definitionURL").unwrap_or("").trim() {
            TIME_URL => Ok(Expr::Time),
            AVOGADRO_URL => Ok(Expr::Num(AVOGADRO)),
            DELAY_URL | RATE_OF_URL => Err(self.malformed(
                owner,
                node,
                "the csymbol delay and rateOf are functions: use them inside <apply>",
            )),
            url => Err(self.unsupported(owner, node, format!("the csymbol '{url}'"))),
        }
    }

    fn unsupported(&self, owner: &Element, node: Node, feature: String) -> SbmlError {
        SbmlError::Unsupported {
            element: owner.clone(),
            feature,
            at: self.at(node),
        }
    }

    fn number(&self, owner: &Element, node: Node) -> Result<f64> {
        if let Some(base) = node.attribute("base")
            && base.trim() != "10"
        {
            return Err(self.unsupported(owner, node, format!("<cn base=\"{base}\">")));
        }
        let parts = split_at_sep(node);
        let kind = node.attribute("type").unwrap_or("real");
        let parse = |s: &str| -> Result<f64> {
            s.trim()
                .parse::<f64>()
                .map_err(|_| self.malformed(owner, node, format!("'{}' is not a number", s.trim())))
        };
        let arity = |n: usize| -> Result<()> {
            if parts.len() == n {
                Ok(())
            } else {
                Err(self.malformed(
                    owner,
                    node,
                    format!("<cn type=\"{kind}\"> holds {n} part(s) separated by <sep/>"),
                ))
            }
        };
        match kind {
            "integer" => {
                arity(1)?;
                let s = parts[0].trim();
                match s.parse::<i64>() {
                    Ok(v) => Ok(v as f64),
                    Err(_) => Err(self.malformed(owner, node, format!("'{s}' is not an integer"))),
                }
            }
            "real" | "double" => {
                arity(1)?;
                parse(&parts[0])
            }
            "e-notation" => {
                arity(2)?;
                let exponent: i32 = parts[1].trim().parse().map_err(|_| {
                    self.malformed(
                        owner,
                        node,
                        format!("'{}' is not an exponent", parts[1].trim()),
                    )
                })?;
                // One decimal conversion of "m e x", so that 1.5 e 3 is exactly 1500.
                parse(&format!("{}e{exponent}", parts[0].trim()))
            }
            "rational" => {
                arity(2)?;
                Ok(parse(&parts[0])? / parse(&parts[1])?)
            }
            other => Err(self.unsupported(owner, node, format!("<cn type=\"{other}\">"))),
        }
    }

    fn piecewise(&self, owner: &Element, node: Node, scope: &Scope) -> Result<Expr<Name>> {
        let mut pieces = Vec::new();
        let mut otherwise = None;
        for child in node.children().filter(Node::is_element) {
            let args: Vec<Node> = child.children().filter(Node::is_element).collect();
            match (child.tag_name().name(), args.as_slice()) {
                ("piece", [value, cond]) if otherwise.is_none() => {
                    let value = self.expr(owner, *value, scope)?;
                    let cond = self.expr(owner, *cond, scope)?.into_bool();
                    pieces.push((value, cond));
                }
                ("otherwise", [value]) if otherwise.is_none() => {
                    otherwise = Some(self.expr(owner, *value, scope)?);
                }
                ("piece", _) => {
                    return Err(self.malformed(
                        owner,
                        child,
                        "<piece> holds a value and a condition",
                    ));
                }
                ("otherwise", _) => {
                    return Err(self.malformed(
                        owner,
                        child,
                        "one <otherwise> with one value, last",
                    ));
                }
                (tag, _) => {
                    return Err(self.malformed(
                        owner,
                        child,
                        format!("<{tag}> inside <piecewise>"),
                    ));
                }
            }
        }
        // Booleans stay booleans only if every value is one.
        let all_bool = pieces.iter().all(|(v, _)| v.ty() == Ty::Bool)
            && otherwise.as_ref().is_none_or(|v| v.ty() == Ty::Bool)
            && !(pieces.is_empty() && otherwise.is_none());
        let unify = |e: Expr<Name>| if all_bool { e } else { e.into_f64() };
        // Without <otherwise> the value is undefined where no piece holds.
        let mut acc = match otherwise {
            Some(v) => unify(v),
            None if all_bool => Expr::Bool(false),
            None => Expr::Num(f64::NAN),
        };
        for (value, cond) in pieces.into_iter().rev() {
            acc = Expr::select(cond, unify(value), acc);
        }
        Ok(acc)
    }

    fn apply(&self, owner: &Element, node: Node, scope: &Scope) -> Result<Expr<Name>> {
        let mut children = node.children().filter(Node::is_element);
        let Some(op) = children.next() else {
            return Err(self.malformed(owner, node, "empty <apply>"));
        };
        let mut args = Vec::new();
        let mut degree = None;
        let mut logbase = None;
        for child in children {
            match child.tag_name().name() {
                "degree" => degree = Some(self.qualifier(owner, child, scope)?),
                "logbase" => logbase = Some(self.qualifier(owner, child, scope)?),
                "bvar" => return Err(self.malformed(owner, child, "<bvar> outside a <lambda>")),
                _ => args.push((child, self.expr(owner, child, scope)?)),
            }
        }
        let name = op.tag_name().name();
        let qualifier_misused = match name {
            "root" => logbase.is_some(),
            "log" => degree.is_some(),
            _ => degree.is_some() || logbase.is_some(),
        };
        if qualifier_misused {
            return Err(self.malformed(
                owner,
                op,
                format!("a qualifier that <{name}> does not take"),
            ));
        }
        if op.tag_name().namespace() != Some(MATHML_NS) {
            return Err(self.malformed(owner, op, format!("<{name}> is not a MathML element")));
        }
        match name {
            "ci" => return self.call(owner, op, args, scope),
            "csymbol" => {
                let url = op.attribute("definitionURL").unwrap_or("").trim();
                let feature = match url {
                    DELAY_URL => "the csymbol delay".to_string(),
                    RATE_OF_URL => "the csymbol rateOf".to_string(),
                    url => format!("the csymbol function '{url}'"),
                };
                return Err(self.unsupported(owner, op, feature));
            }
            _ => {}
        }
        let args: Vec<Expr<Name>> = args.into_iter().map(|(_, e)| e).collect();
        self.operator(owner, op, name, args, degree, logbase)
    }

    fn qualifier(&self, owner: &Element, node: Node, scope: &Scope) -> Result<Expr<Name>> {
        let inner = self.single_child(owner, node)?;
        Ok(self.expr(owner, inner, scope)?.into_f64())
    }

    fn operator(
        &self,
        owner: &Element,
        op: Node,
        name: &str,
        args: Vec<Expr<Name>>,
        degree: Option<Expr<Name>>,
        logbase: Option<Expr<Name>>,
    ) -> Result<Expr<Name>> {
        let n = args.len();
        let arity = |ok: bool, expected: &str| -> Result<()> {
            if ok {
                Ok(())
            } else {
                Err(self.malformed(
                    owner,
                    op,
                    format!("<{name}> takes {expected} argument(s), not {n}"),
                ))
            }
        };
        let nums = |args: Vec<Expr<Name>>| args.into_iter().map(Expr::into_f64).collect::<Vec<_>>();
        let fold = |args: Vec<Expr<Name>>, op: BinOp| {
            let mut it = args.into_iter();
            let first = it.next().expect("checked arity");
            it.fold(first, |acc, e| Expr::binary(op, acc, e))
        };
        let one = |args: Vec<Expr<Name>>| nums(args).pop().expect("checked arity");
        let recip = |e: Expr<Name>| Expr::binary(BinOp::Div, Expr::Num(1.0), e);
        if let Some(f) = elementary(name) {
            arity(n == 1, "1")?;
            return Ok(Expr::unary(f, one(args)));
        }
        if let Some((f, reciprocal_of_result)) = reciprocal(name) {
            arity(n == 1, "1")?;
            let x = one(args);
            return Ok(if reciprocal_of_result {
                recip(Expr::unary(f, x))
            } else {
                Expr::unary(f, recip(x))
            });
        }
        Ok(match name {
            "plus" if n == 0 => Expr::Num(0.0),
            "plus" => fold(nums(args), BinOp::Add),
            "times" if n == 0 => Expr::Num(1.0),
            "times" => fold(nums(args), BinOp::Mul),
            "minus" => {
                arity(n >= 1, "1 or more")?;
                if n == 1 {
                    Expr::unary(UnOp::Neg, one(args))
                } else {
                    fold(nums(args), BinOp::Sub)
                }
            }
            "divide" | "power" | "quotient" | "rem" => {
                arity(n == 2, "2")?;
                let mut a = nums(args);
                let (y, x) = (a.pop().unwrap(), a.pop().unwrap());
                match name {
                    "divide" => Expr::binary(BinOp::Div, x, y),
                    "power" => Expr::binary(BinOp::Pow, x, y),
                    "quotient" => Expr::unary(UnOp::Trunc, Expr::binary(BinOp::Div, x, y)),
                    _ => Expr::binary(BinOp::Rem, x, y),
                }
            }
            "root" => {
                arity(n == 1, "1")?;
                let x = one(args);
                match degree {
                    None | Some(Expr::Num(2.0)) => Expr::unary(UnOp::Sqrt, x),
                    Some(d) => Expr::binary(BinOp::Pow, x, recip(d)),
                }
            }
            "log" => {
                arity(n == 1, "1")?;
                let x = one(args);
                match logbase {
                    None | Some(Expr::Num(10.0)) => Expr::unary(UnOp::Log10, x),
                    Some(b) => Expr::binary(
                        BinOp::Div,
                        Expr::unary(UnOp::Ln, x),
                        Expr::unary(UnOp::Ln, b),
                    ),
                }
            }
            "min" | "max" => {
                arity(n >= 1, "1 or more")?;
                fold(
                    nums(args),
                    if name == "min" {
                        BinOp::Min
                    } else {
                        BinOp::Max
                    },
                )
            }
            _ => match logic(name, args, &arity)? {
                Some(e) => e,
                None => {
                    return Err(self.malformed(
                        owner,
                        op,
                        format!("unknown MathML operator <{name}>"),
                    ));
                }
            },
        })
    }

    fn call(
        &self,
        owner: &Element,
        op: Node,
        args: Vec<(Node, Expr<Name>)>,
        scope: &Scope,
    ) -> Result<Expr<Name>> {
        let name = text(op);
        let id = name.trim();
        let Some(function) = self.functions.get(id) else {
            return Err(SbmlError::Invalid {
                element: owner.clone(),
                message: format!("'{id}' is called but is no function definition"),
                at: self.at(op),
            });
        };
        if scope.calls.contains(&id) {
            return Err(SbmlError::Invalid {
                element: owner.clone(),
                message: format!(
                    "function '{id}' calls itself (through {})",
                    scope.calls.join(" -> ")
                ),
                at: self.at(op),
            });
        }
        if function.params.len() != args.len() {
            return Err(self.malformed(
                owner,
                op,
                format!(
                    "function '{id}' takes {} argument(s), not {}",
                    function.params.len(),
                    args.len()
                ),
            ));
        }
        let bound: HashMap<String, Expr<Name>> = function
            .params
            .iter()
            .cloned()
            .zip(args.into_iter().map(|(_, e)| e))
            .collect();
        let mut calls = scope.calls.to_vec();
        calls.push(id);
        let inner = Scope {
            bound: Some(&bound),
            calls: &calls,
        };
        self.expr(owner, function.body, &inner)
    }
}

/// MathML's one-argument functions that are one [`UnOp`].
fn elementary(name: &str) -> Option<UnOp> {
    Some(match name {
        "abs" => UnOp::Abs,
        "exp" => UnOp::Exp,
        "ln" => UnOp::Ln,
        "floor" => UnOp::Floor,
        "ceiling" => UnOp::Ceil,
        "factorial" => UnOp::Factorial,
        "sin" => UnOp::Sin,
        "cos" => UnOp::Cos,
        "tan" => UnOp::Tan,
        "sinh" => UnOp::Sinh,
        "cosh" => UnOp::Cosh,
        "tanh" => UnOp::Tanh,
        "arcsin" => UnOp::Asin,
        "arccos" => UnOp::Acos,
        "arctan" => UnOp::Atan,
        "arcsinh" => UnOp::Asinh,
        "arccosh" => UnOp::Acosh,
        "arctanh" => UnOp::Atanh,
        _ => return None,
    })
}

/// The reciprocal functions: `(f, true)` is `1 / f(x)`, `(f, false)` is `f(1 / x)`.
fn reciprocal(name: &str) -> Option<(UnOp, bool)> {
    Some(match name {
        "sec" => (UnOp::Cos, true),
        "csc" => (UnOp::Sin, true),
        "cot" => (UnOp::Tan, true),
        "sech" => (UnOp::Cosh, true),
        "csch" => (UnOp::Sinh, true),
        "coth" => (UnOp::Tanh, true),
        "arcsec" => (UnOp::Acos, false),
        "arccsc" => (UnOp::Asin, false),
        "arccot" => (UnOp::Atan, false),
        "arcsech" => (UnOp::Acosh, false),
        "arccsch" => (UnOp::Asinh, false),
        "arccoth" => (UnOp::Atanh, false),
        _ => return None,
    })
}

/// The text of an element's text children.
fn text<'a>(node: Node<'a, '_>) -> String {
    node.children()
        .filter(Node::is_text)
        .filter_map(|n| n.text())
        .collect()
}

/// The text of a `<cn>`, split at its `<sep/>` children.
fn split_at_sep(node: Node) -> Vec<String> {
    let mut parts = vec![String::new()];
    for child in node.children() {
        if child.is_element() && child.tag_name().name() == "sep" {
            parts.push(String::new());
        } else if let Some(t) = child.text().filter(|_| child.is_text()) {
            parts.last_mut().unwrap().push_str(t);
        }
    }
    parts
}

/// The relational and logical operators (n-ary where MathML allows), or `None` for a name
/// that is neither.
fn logic(
    name: &str,
    args: Vec<Expr<Name>>,
    arity: &dyn Fn(bool, &str) -> Result<()>,
) -> Result<Option<Expr<Name>>> {
    let n = args.len();
    let nums = |args: Vec<Expr<Name>>| args.into_iter().map(Expr::into_f64).collect::<Vec<_>>();
    let bools = |args: Vec<Expr<Name>>| args.into_iter().map(Expr::into_bool).collect::<Vec<_>>();
    let fold = |args: Vec<Expr<Name>>, op: BinOp| {
        let mut it = args.into_iter();
        let first = it.next().expect("checked arity");
        it.fold(first, |acc, e| Expr::binary(op, acc, e))
    };
    Ok(Some(match name {
        "eq" | "gt" | "lt" | "geq" | "leq" => {
            arity(n >= 1, "1 or more")?;
            let cmp = match name {
                "eq" => BinOp::Eq,
                "gt" => BinOp::Gt,
                "lt" => BinOp::Lt,
                "geq" => BinOp::Ge,
                _ => BinOp::Le,
            };
            let a = nums(args);
            let links: Vec<Expr<Name>> = a
                .windows(2)
                .map(|w| Expr::binary(cmp, w[0].clone(), w[1].clone()))
                .collect();
            if links.is_empty() {
                Expr::Bool(true)
            } else {
                fold(links, BinOp::And)
            }
        }
        "neq" => {
            arity(n == 2, "2")?;
            let mut a = nums(args);
            let (y, x) = (a.pop().unwrap(), a.pop().unwrap());
            Expr::binary(BinOp::Ne, x, y)
        }
        "and" if n == 0 => Expr::Bool(true),
        "and" => fold(bools(args), BinOp::And),
        "or" if n == 0 => Expr::Bool(false),
        "or" => fold(bools(args), BinOp::Or),
        "xor" if n == 0 => Expr::Bool(false),
        "xor" => {
            let mut it = bools(args).into_iter();
            let first = it.next().unwrap();
            it.fold(first, |acc, e| {
                Expr::select(acc, Expr::unary(UnOp::Not, e.clone()), e)
            })
        }
        "not" => {
            arity(n == 1, "1")?;
            Expr::unary(UnOp::Not, bools(args).pop().unwrap())
        }
        "implies" => {
            arity(n == 2, "2")?;
            let mut a = bools(args);
            let (y, x) = (a.pop().unwrap(), a.pop().unwrap());
            Expr::binary(BinOp::Or, Expr::unary(UnOp::Not, x), y)
        }
        _ => return Ok(None),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(body: &str) -> Result<Expr<Name>> {
        let text = format!(
            r#"<r><listOfFunctionDefinitions>
<f id="twice"><math xmlns="{MATHML_NS}"><lambda><bvar><ci>x</ci></bvar><apply><times/><cn>2</cn><ci>x</ci></apply></lambda></math></f>
<f id="quad"><math xmlns="{MATHML_NS}"><lambda><bvar><ci>x</ci></bvar><apply><ci>twice</ci><apply><ci>twice</ci><ci>x</ci></apply></apply></lambda></math></f>
<f id="loop"><math xmlns="{MATHML_NS}"><lambda><bvar><ci>x</ci></bvar><apply><ci>loop</ci><ci>x</ci></apply></lambda></math></f>
</listOfFunctionDefinitions><math xmlns="{MATHML_NS}">{body}</math></r>"#
        );
        let doc = Document::parse(&text).expect("xml");
        let mut reader = MathReader::new(&doc);
        let owner = Element {
            tag: "test".into(),
            id: None,
        };
        for f in doc.descendants().filter(|n| n.has_tag_name("f")) {
            let math = f.first_element_child().unwrap();
            reader.define(&owner, f.attribute("id").unwrap(), math)?;
        }
        let math = doc.root_element().last_element_child().unwrap();
        reader.read(&owner, math)
    }

    /// The value of a tree without identifiers (booleans as 1 and 0).
    fn value(e: &Expr<Name>) -> f64 {
        match e {
            Expr::Num(v) => *v,
            Expr::Bool(b) => f64::from(*b),
            Expr::Unary(UnOp::Not, a) => f64::from(value(a) == 0.0),
            Expr::Unary(UnOp::BoolToF64, a) => value(a),
            Expr::Unary(op, a) => op.eval(value(a)),
            Expr::Binary(BinOp::And, a, b) => f64::from(value(a) != 0.0 && value(b) != 0.0),
            Expr::Binary(BinOp::Or, a, b) => f64::from(value(a) != 0.0 || value(b) != 0.0),
            Expr::Binary(op, a, b) if op.result() == Ty::Bool => {
                f64::from(op.eval_cmp(value(a), value(b)))
            }
            Expr::Binary(op, a, b) => op.eval_f64(value(a), value(b)),
            Expr::Select(c, a, b) => {
                if value(c) != 0.0 {
                    value(a)
                } else {
                    value(b)
                }
            }
            Expr::Var(_) | Expr::Time => panic!("not constant"),
        }
    }

    fn eval(body: &str) -> f64 {
        value(&read(body).unwrap_or_else(|e| panic!("{body}: {e}")))
    }

    #[test]
    fn numbers_in_every_notation() {
        assert_eq!(eval("<cn type=\"integer\"> 42 </cn>"), 42.0);
        assert_eq!(eval("<cn> -1.5e-3 </cn>"), -1.5e-3);
        assert_eq!(eval("<cn type=\"e-notation\"> 1.5 <sep/> 3 </cn>"), 1500.0);
        assert_eq!(eval("<cn type=\"rational\"> 1 <sep/> 4 </cn>"), 0.25);
        assert_eq!(eval("<cn> INF </cn>"), f64::INFINITY);
        assert!(eval("<notanumber/>").is_nan());
        assert_eq!(eval("<exponentiale/>"), std::f64::consts::E);
    }

    #[test]
    fn operators_and_their_arities() {
        assert_eq!(eval("<apply><plus/></apply>"), 0.0);
        assert_eq!(eval("<apply><times/></apply>"), 1.0);
        assert_eq!(eval("<apply><minus/><cn>3</cn></apply>"), -3.0);
        assert_eq!(
            eval("<apply><minus/><cn>10</cn><cn>3</cn><cn>2</cn></apply>"),
            5.0
        );
        assert_eq!(
            eval("<apply><root/><degree><cn>3</cn></degree><cn>27</cn></apply>"),
            3.0
        );
        assert_eq!(eval("<apply><root/><cn>16</cn></apply>"), 4.0);
        assert_eq!(
            eval("<apply><log/><logbase><cn>2</cn></logbase><cn>8</cn></apply>"),
            3.0
        );
        assert_eq!(eval("<apply><log/><cn>1000</cn></apply>"), 3.0);
        assert_eq!(
            eval("<apply><quotient/><cn>-7</cn><cn>2</cn></apply>"),
            -3.0
        );
        assert_eq!(eval("<apply><rem/><cn>-7</cn><cn>2</cn></apply>"), -1.0);
        assert_eq!(eval("<apply><factorial/><cn>5</cn></apply>"), 120.0);
        assert_eq!(eval("<apply><ceiling/><cn>-1.5</cn></apply>"), -1.0);
        assert_eq!(
            eval("<apply><max/><cn>1</cn><cn>4</cn><cn>2</cn></apply>"),
            4.0
        );
        let sec = eval("<apply><sec/><cn>0.5</cn></apply>");
        assert!((sec - 1.0 / 0.5f64.cos()).abs() < 1e-15);
        let arccoth = eval("<apply><arccoth/><cn>2</cn></apply>");
        assert!((arccoth - 0.5f64.atanh()).abs() < 1e-15);
        for bad in [
            "<apply><divide/><cn>1</cn></apply>",
            "<apply><neq/><cn>1</cn><cn>2</cn><cn>3</cn></apply>",
            "<apply><not/></apply>",
            "<apply><sin/><cn>1</cn><cn>2</cn></apply>",
            "<apply><plus/><degree><cn>2</cn></degree><cn>1</cn></apply>",
        ] {
            assert!(matches!(read(bad), Err(SbmlError::MathMl { .. })), "{bad}");
        }
    }

    #[test]
    fn logic_chains_and_piecewise() {
        assert_eq!(
            eval("<apply><lt/><cn>1</cn><cn>2</cn><cn>3</cn></apply>"),
            1.0
        );
        assert_eq!(
            eval("<apply><lt/><cn>1</cn><cn>3</cn><cn>2</cn></apply>"),
            0.0
        );
        assert_eq!(eval("<apply><xor/><true/><true/><true/></apply>"), 1.0);
        assert_eq!(eval("<apply><xor/><true/><false/><true/></apply>"), 0.0);
        assert_eq!(eval("<apply><implies/><false/><false/></apply>"), 1.0);
        assert_eq!(eval("<apply><implies/><true/><false/></apply>"), 0.0);
        assert_eq!(eval("<apply><and/></apply>"), 1.0);
        // A number where a bool is expected is true when non-zero, and the reverse.
        assert_eq!(eval("<apply><and/><cn>2</cn><true/></apply>"), 1.0);
        assert_eq!(eval("<apply><plus/><true/><true/></apply>"), 2.0);
        let pw = |x: &str| {
            eval(&format!(
                "<piecewise><piece><cn>1</cn><apply><lt/><cn>{x}</cn><cn>0</cn></apply></piece>\
                 <piece><cn>2</cn><apply><lt/><cn>{x}</cn><cn>1</cn></apply></piece>\
                 <otherwise><cn>3</cn></otherwise></piecewise>"
            ))
        };
        assert_eq!((pw("-1"), pw("0.5"), pw("5")), (1.0, 2.0, 3.0));
        let undefined = "<piecewise><piece><cn>1</cn><false/></piece></piecewise>";
        assert!(eval(undefined).is_nan());
    }

    #[test]
    fn function_calls_are_inlined() {
        assert_eq!(eval("<apply><ci> quad </ci><cn>3</cn></apply>"), 12.0);
        assert!(matches!(
            read("<apply><ci>twice</ci><cn>1</cn><cn>2</cn></apply>"),
            Err(SbmlError::MathMl { .. })
        ));
        let e = read("<apply><ci>loop</ci><cn>1</cn></apply>").unwrap_err();
        assert!(e.to_string().contains("calls itself"), "{e}");
        let e = read("<apply><ci>nothing</ci><cn>1</cn></apply>").unwrap_err();
        assert!(e.to_string().contains("no function definition"), "{e}");
    }
}
