//! ASCII PLY records: tokens, and the check of one line against its element's properties.

use super::{precision_of, ElementInfo, PropertyKind, ScalarType};
use crate::io::chunk::{parse_num, range_error, BadNumber};
use crate::io::{FormatError, Location};
use std::path::Path;

/// Byte spans of the whitespace-separated tokens of `line`, offset by `base`.
pub(crate) fn tokenize(line: &[u8], base: usize, out: &mut Vec<(usize, usize)>) {
    out.clear();
    let mut i = 0;
    while i < line.len() {
        while i < line.len() && line[i].is_ascii_whitespace() {
            i += 1;
        }
        if i == line.len() {
            break;
        }
        let s = i;
        while i < line.len() && !line[i].is_ascii_whitespace() {
            i += 1;
        }
        out.push((base + s, base + i));
    }
}

/// Parses an ASCII integer token of type `ty`.
fn parse_int(tok: &[u8], ty: ScalarType) -> Option<i64> {
    let (lo, hi) = ty.int_range()?;
    let v = std::str::from_utf8(tok).ok()?.parse::<i64>().ok()?;
    (lo..=hi).contains(&v).then_some(v)
}

/// Whether an ASCII token is a valid value of type `ty` (a float within its type's range).
fn valid_token(tok: &[u8], ty: ScalarType) -> Result<(), BadNumber> {
    if ty.is_float() {
        parse_num(tok, precision_of(ty)).map(|_| ())
    } else {
        parse_int(tok, ty).map(|_| ()).ok_or(BadNumber::NotANumber)
    }
}

/// Checks the tokens of one ASCII line against `el`'s properties, and
/// records in `prop_tok` the index of each property's first token.
pub(crate) fn check_ascii_record(
    path: &Path,
    line_no: u64,
    el: &ElementInfo,
    index: u64,
    buf: &[u8],
    toks: &[(usize, usize)],
    prop_tok: &mut Vec<usize>,
) -> Result<(), FormatError> {
    let invalid = |expected: String, t: (usize, usize)| FormatError::InvalidValue {
        path: path.to_path_buf(),
        at: Location::Line(line_no),
        expected,
        found: format!("`{}`", buf[t.0..t.1].escape_ascii()),
    };
    prop_tok.clear();
    let mut need = 0usize;
    let mut at_least = false;
    for p in &el.properties {
        prop_tok.push(need);
        match p.kind {
            PropertyKind::Scalar(_) => need += 1,
            PropertyKind::List { count, .. } => {
                let Some(&t) = toks.get(need) else {
                    need += 1;
                    at_least = true;
                    break;
                };
                let n = parse_int(&buf[t.0..t.1], count).filter(|&n| n >= 0);
                let Some(n) = n else {
                    return Err(invalid(
                        format!(
                            "a non-negative {} list length for property `{}` (value {})",
                            count.name(),
                            p.name,
                            need + 1
                        ),
                        t,
                    ));
                };
                need = need.saturating_add(1).saturating_add(n as usize);
            }
        }
    }
    if at_least || need != toks.len() {
        return Err(FormatError::TokenCount {
            path: path.to_path_buf(),
            at: Location::Line(line_no),
            expected: format!(
                "{}{need} values for element `{}`",
                if at_least { "at least " } else { "" },
                el.name
            ),
            found: toks.len().to_string(),
        });
    }
    for (i, p) in el.properties.iter().enumerate() {
        let first = prop_tok[i];
        let (ty, range) = match p.kind {
            PropertyKind::Scalar(t) => (t, first..first + 1),
            PropertyKind::List { item, .. } => {
                let end = prop_tok.get(i + 1).copied().unwrap_or(toks.len());
                (item, first + 1..end)
            }
        };
        for k in range {
            let t = toks[k];
            match valid_token(&buf[t.0..t.1], ty) {
                Ok(()) => {}
                Err(BadNumber::NotANumber) => {
                    return Err(invalid(
                        format!(
                            "a {} value for property `{}` (value {})",
                            ty.name(),
                            p.name,
                            k + 1
                        ),
                        t,
                    ))
                }
                Err(BadNumber::OutOfRange) => {
                    return Err(range_error(
                        path,
                        Location::Line(line_no),
                        precision_of(ty),
                        &format!("value `{}` of {} number {index}", p.name, el.name),
                        &format!("`{}`", buf[t.0..t.1].escape_ascii()),
                    ))
                }
            }
        }
    }
    Ok(())
}
