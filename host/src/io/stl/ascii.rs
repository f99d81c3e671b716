//! The ASCII STL grammar: `solid name`, then `facet [normal i j k] / outer loop / vertex x y z`
//! ×3 `/ endloop / endfacet` repeated, then `endsolid [name]`; several solids may follow each
//! other. Keywords are case-insensitive; tokens are separated by any whitespace. Facet normals
//! are read (they must be numbers) but not kept: genu recomputes normals from the corners.

/// A problem at a line of the text (1-based).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct AsciiError {
    pub line: usize,
    pub message: String,
}

/// What the text holds: the first solid's name and every corner, three per facet, in file units.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct AsciiSolid {
    pub name: String,
    pub corners: Vec<[f64; 3]>,
}

/// Whitespace-separated tokens with their line numbers.
struct Tokens<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    current: Vec<(usize, &'a str)>,
    pos: usize,
    last_line: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Self {
        Self {
            lines: text.lines().enumerate(),
            current: Vec::new(),
            pos: 0,
            last_line: 1,
        }
    }

    fn peek(&mut self) -> Option<(usize, &'a str)> {
        while self.pos >= self.current.len() {
            let (i, line) = self.lines.next()?;
            self.last_line = i + 1;
            self.current = line.split_whitespace().map(|t| (i + 1, t)).collect();
            self.pos = 0;
        }
        Some(self.current[self.pos])
    }

    fn next(&mut self) -> Option<(usize, &'a str)> {
        let t = self.peek()?;
        self.pos += 1;
        Some(t)
    }

    /// The remaining tokens of `line`, joined by single spaces.
    fn rest_of_line(&mut self, line: usize) -> String {
        let mut words = Vec::new();
        while let Some((l, t)) = self.peek() {
            if l != line {
                break;
            }
            words.push(t);
            self.pos += 1;
        }
        words.join(" ")
    }
}

fn err(line: usize, message: impl Into<String>) -> AsciiError {
    AsciiError {
        line,
        message: message.into(),
    }
}

fn is(token: &str, keyword: &str) -> bool {
    token.eq_ignore_ascii_case(keyword)
}

fn expect(tokens: &mut Tokens<'_>, keyword: &str, context: &str) -> Result<usize, AsciiError> {
    match tokens.next() {
        Some((line, t)) if is(t, keyword) => Ok(line),
        Some((line, t)) => Err(err(
            line,
            format!("expected '{keyword}' {context}, found '{t}'"),
        )),
        None => Err(err(
            tokens.last_line,
            format!("file ends where '{keyword}' was expected {context}"),
        )),
    }
}

fn number(tokens: &mut Tokens<'_>, what: &str) -> Result<(usize, f64), AsciiError> {
    match tokens.next() {
        Some((line, t)) => t
            .parse::<f64>()
            .map(|x| (line, x))
            .map_err(|_| err(line, format!("expected a number for {what}, found '{t}'"))),
        None => Err(err(
            tokens.last_line,
            format!("file ends where a number for {what} was expected"),
        )),
    }
}

/// Parses the whole text.
pub(super) fn parse(text: &str) -> Result<AsciiSolid, AsciiError> {
    let mut tokens = Tokens::new(text);
    let solid_line = expect(&mut tokens, "solid", "at the start of an ASCII STL")?;
    let name = tokens.rest_of_line(solid_line);
    let mut corners = Vec::new();
    let mut open_solid = Some(solid_line);
    loop {
        match tokens.next() {
            Some((line, t)) if is(t, "facet") && open_solid.is_some() => {
                facet(&mut tokens, line, &mut corners)?;
            }
            Some((line, t)) if is(t, "endsolid") && open_solid.is_some() => {
                tokens.rest_of_line(line); // the optional name
                open_solid = None;
            }
            Some((line, t)) if is(t, "solid") && open_solid.is_none() => {
                tokens.rest_of_line(line);
                open_solid = Some(line);
            }
            Some((line, t)) => {
                let wanted = if open_solid.is_some() {
                    "'facet' or 'endsolid'"
                } else {
                    "'solid' or the end of the file"
                };
                return Err(err(line, format!("expected {wanted}, found '{t}'")));
            }
            None => match open_solid {
                None => return Ok(AsciiSolid { name, corners }),
                Some(opened) => {
                    return Err(err(
                        tokens.last_line,
                        format!("file ends before 'endsolid' (solid opened at line {opened})"),
                    ));
                }
            },
        }
    }
}

/// One facet after its `facet` keyword (at `line`).
fn facet(
    tokens: &mut Tokens<'_>,
    line: usize,
    corners: &mut Vec<[f64; 3]>,
) -> Result<(), AsciiError> {
    let context = format!("in the facet at line {line}");
    if tokens.peek().is_some_and(|(_, t)| is(t, "normal")) {
        tokens.next();
        for axis in ["normal i", "normal j", "normal k"] {
            number(tokens, axis)?; // normals are recomputed; NaN normals are tolerated
        }
    }
    expect(tokens, "outer", &context)?;
    expect(tokens, "loop", &context)?;
    let mut count = 0usize;
    while tokens.peek().is_some_and(|(_, t)| is(t, "vertex")) {
        tokens.next();
        let mut v = [0.0; 3];
        for (k, axis) in ["vertex x", "vertex y", "vertex z"].iter().enumerate() {
            let (at, x) = number(tokens, axis)?;
            if !x.is_finite() {
                return Err(err(at, format!("non-finite coordinate {x} for {axis}")));
            }
            v[k] = x;
        }
        count += 1;
        if count <= 3 {
            corners.push(v);
        }
    }
    if count != 3 {
        return Err(err(
            line,
            format!("the facet at line {line} has {count} vertices, expected 3"),
        ));
    }
    expect(tokens, "endloop", &context)?;
    expect(tokens, "endfacet", &context)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    // Exact comparisons where values pass through unchanged; knots are gait2392's own values.
    #![allow(clippy::float_cmp, clippy::approx_constant)]
    use super::*;

    const ONE: &str = "solid tri one\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   \
                       vertex 1 0 0\n   vertex 0 1 0\n  endloop\n endfacet\nendsolid tri one\n";

    #[test]
    fn reads_one_facet_and_its_name() {
        let s = parse(ONE).unwrap();
        assert_eq!(s.name, "tri one");
        assert_eq!(
            s.corners,
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        );
    }

    #[test]
    fn keywords_are_case_insensitive_and_normal_optional_and_solids_can_repeat() {
        let text = "SOLID\nFACET OUTER LOOP VERTEX 0 0 0 VERTEX 1 0 0 VERTEX 0 1 0 ENDLOOP ENDFACET \
                    ENDSOLID\nsolid b\nfacet normal nan nan nan outer loop vertex 0 0 1 vertex 1 0 1 \
                    vertex 0 1 1 endloop endfacet endsolid b";
        let s = parse(text).unwrap();
        assert_eq!(s.corners.len(), 6);
        assert_eq!(s.corners[5], [0.0, 1.0, 1.0]);
    }

    #[test]
    fn errors_name_the_line() {
        let bad_number = ONE.replace("vertex 1 0 0", "vertex 1 zero 0");
        assert_eq!(
            parse(&bad_number).unwrap_err(),
            err(5, "expected a number for vertex y, found 'zero'")
        );
        let four = ONE.replace("vertex 0 1 0", "vertex 0 1 0\n vertex 1 1 0");
        let e = parse(&four).unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.message.contains("has 4 vertices, expected 3"), "{e:?}");
        let nan = ONE.replace("vertex 1 0 0", "vertex 1 NaN 0");
        let e = parse(&nan).unwrap_err();
        assert_eq!(e.line, 5);
        assert!(e.message.contains("non-finite"), "{e:?}");
        let truncated = &ONE[..ONE.find("endloop").unwrap()];
        let e = parse(truncated).unwrap_err();
        assert_eq!(e.line, 7); // the last (blank) line of the truncated text
        assert!(e.message.contains("file ends"), "{e:?}");
        let no_end = &ONE[..ONE.find("endsolid").unwrap()];
        let e = parse(no_end).unwrap_err();
        assert!(e.message.contains("before 'endsolid'"), "{e:?}");
        assert_eq!(parse("facet").unwrap_err().line, 1);
        let junk = ONE.replace("endfacet", "endfacet\n bogus");
        assert_eq!(
            parse(&junk).unwrap_err(),
            err(9, "expected 'facet' or 'endsolid', found 'bogus'")
        );
    }
}
