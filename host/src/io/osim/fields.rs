//! Reading typed property values out of elements, with errors that name the file, the line, the
//! property and the object it belongs to.

use std::path::Path;

use super::OsimError;
use super::function::{Function, Spline, SplineError};
use super::xml::Element;

/// The file being read, for error messages.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ctx<'a> {
    pub path: &'a Path,
}

impl Ctx<'_> {
    /// An [`OsimError::Invalid`] at `line`.
    pub fn invalid(&self, line: usize, message: impl Into<String>) -> OsimError {
        OsimError::Invalid {
            path: self.path.to_path_buf(),
            line,
            message: message.into(),
        }
    }

    /// The child `<tag>` of `el`, or an error naming `owner` (e.g. "body 'pelvis'").
    pub fn required<'e>(
        &self,
        el: &'e Element,
        tag: &str,
        owner: &str,
    ) -> Result<&'e Element, OsimError> {
        el.child(tag)
            .ok_or_else(|| self.invalid(el.line, format!("{owner} has no <{tag}>")))
    }

    /// All numbers of an element's text, each finite.
    pub fn numbers(&self, el: &Element, owner: &str) -> Result<Vec<f64>, OsimError> {
        el.trimmed()
            .split_whitespace()
            .map(|w| match w.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                Ok(_) => Err(self.invalid(
                    el.line,
                    format!("<{}> of {owner}: '{w}' is not a finite number", el.name),
                )),
                Err(_) => Err(self.invalid(
                    el.line,
                    format!("<{}> of {owner}: expected a number, found '{w}'", el.name),
                )),
            })
            .collect()
    }

    /// Exactly `N` numbers.
    pub fn fixed<const N: usize>(&self, el: &Element, owner: &str) -> Result<[f64; N], OsimError> {
        let v = self.numbers(el, owner)?;
        v.as_slice().try_into().map_err(|_| {
            self.invalid(
                el.line,
                format!(
                    "<{}> of {owner}: expected {N} numbers, found {}",
                    el.name,
                    v.len()
                ),
            )
        })
    }

    /// One number.
    pub fn number(&self, el: &Element, owner: &str) -> Result<f64, OsimError> {
        self.fixed::<1>(el, owner).map(|[x]| x)
    }

    /// The required child `<tag>` as one number.
    pub fn number_of(&self, el: &Element, tag: &str, owner: &str) -> Result<f64, OsimError> {
        self.number(self.required(el, tag, owner)?, owner)
    }

    /// Child `<tag>` as `N` numbers, or `default` when absent.
    pub fn fixed_or<const N: usize>(
        &self,
        el: &Element,
        tag: &str,
        owner: &str,
        default: [f64; N],
    ) -> Result<[f64; N], OsimError> {
        match el.child(tag) {
            Some(c) => self.fixed::<N>(c, owner),
            None => Ok(default),
        }
    }

    /// Child `<tag>` as `true`/`false`, or `default` when absent.
    pub fn bool_or(
        &self,
        el: &Element,
        tag: &str,
        owner: &str,
        default: bool,
    ) -> Result<bool, OsimError> {
        let Some(c) = el.child(tag) else {
            return Ok(default);
        };
        match c.trimmed() {
            "true" | "1" => Ok(true),
            "false" | "0" => Ok(false),
            other => Err(self.invalid(
                c.line,
                format!("<{tag}> of {owner}: expected true or false, found '{other}'"),
            )),
        }
    }

    /// A function element (`Constant`, `LinearFunction`, `SimmSpline`, `NaturalCubicSpline`,
    /// `MultiplierFunction`).
    pub fn function(&self, el: &Element, owner: &str) -> Result<Function, OsimError> {
        let spline_error =
            |e: SplineError| self.invalid(el.line, format!("<{}> of {owner}: {e}", el.name));
        match el.name.as_str() {
            "Constant" => Ok(Function::Constant {
                value: self.number_of(el, "value", owner)?,
            }),
            "LinearFunction" => {
                let [slope, intercept] =
                    self.fixed(self.required(el, "coefficients", owner)?, owner)?;
                Ok(Function::Linear { slope, intercept })
            }
            "SimmSpline" | "NaturalCubicSpline" => {
                let x = self.numbers(self.required(el, "x", owner)?, owner)?;
                let y = self.numbers(self.required(el, "y", owner)?, owner)?;
                let spline = if el.name == "SimmSpline" {
                    Spline::simm(x, y)
                } else {
                    Spline::natural(x, y)
                };
                spline.map(Function::Spline).map_err(spline_error)
            }
            "MultiplierFunction" => {
                let scale = match el.child("scale") {
                    Some(s) => self.number(s, owner)?,
                    None => 1.0,
                };
                let inner = self.find_function(el, owner)?.ok_or_else(|| {
                    self.invalid(
                        el.line,
                        format!("<MultiplierFunction> of {owner} has no function"),
                    )
                })?;
                Ok(Function::Multiplier {
                    scale,
                    function: Box::new(inner),
                })
            }
            other => Err(self.invalid(
                el.line,
                format!(
                    "{owner}: unsupported function type <{other}> (genu reads Constant, \
                         LinearFunction, SimmSpline, NaturalCubicSpline, MultiplierFunction)"
                ),
            )),
        }
    }

    /// The function among `parent`'s children: a function element, or one inside a
    /// `<function>` wrapper (older files). `None` when there is none.
    pub fn find_function(
        &self,
        parent: &Element,
        owner: &str,
    ) -> Result<Option<Function>, OsimError> {
        for c in &parent.children {
            if is_function_tag(&c.name) {
                return self.function(c, owner).map(Some);
            }
            if c.name == "function" {
                return match c.children.first() {
                    Some(inner) => self.function(inner, owner).map(Some),
                    None => Ok(None),
                };
            }
        }
        Ok(None)
    }
}

/// Tags that are function objects (known ones, and OpenSim's others, which are then reported as
/// unsupported rather than silently skipped).
fn is_function_tag(tag: &str) -> bool {
    matches!(
        tag,
        "Constant" | "LinearFunction" | "SimmSpline" | "NaturalCubicSpline" | "MultiplierFunction"
    ) || tag.ends_with("Function")
        || tag.ends_with("Spline")
}

/// The last segment of a component path: `/jointset/knee_r/knee_angle_r` → `knee_angle_r`.
pub(crate) fn last_segment(path: &str) -> &str {
    path.trim_end_matches('/')
        .rsplit('/')
        .next()
        .unwrap_or(path)
}
