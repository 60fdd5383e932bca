//! Units as files write them, in one place: every reader maps a unit string through
//! [`divisor`], and a unit it does not know is refused, naming where it was found, instead of
//! falling back to a default. Spellings are compared without case, spaces, `.`, `*`, `·`, `-`
//! and `_`, and with long names (`millimeter`, `Newton-meter`) and the 4-character truncations
//! some C3D writers store (`mete`, `Nmete`) accepted, as is the old Vicon `Nt` for the newton
//! (`ntmm`, seen in c3d.org's TESTBPI.c3d).

/// What a unit measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// A length (to metres).
    Length,
    /// A force (to newtons).
    Force,
    /// A moment (to newton-metres).
    Moment,
}

impl Quantity {
    /// The units known for this quantity, for messages.
    pub fn known(self) -> &'static str {
        match self {
            Quantity::Length => "mm, cm, m or in",
            Quantity::Force => "N or kN",
            Quantity::Moment => "N·mm or N·m (also written Nmm, N.mm, N-m, Newton-meter, …)",
        }
    }
}

/// `unit` lower-cased without spaces, `.`, `*`, `·`, `-`, `_` and NUL padding.
fn normalised(unit: &str) -> String {
    unit.chars()
        .filter(|c| !matches!(c, ' ' | '.' | '*' | '·' | '-' | '_' | '\0' | '\t'))
        .flat_map(char::to_lowercase)
        .collect()
}

/// Whether `u` is `word`, a plural of it, or a truncation of it of at least `min` characters.
fn spells(u: &str, word: &str, min: usize) -> bool {
    u == word || u == format!("{word}s") || (u.len() >= min && word.starts_with(u))
}

/// What a value in `unit` is divided by to give SI (m, N, N·m): `mm` → 1000, `in` → 1/0.0254,
/// `kN` → 0.001, …; `None` for a unit of another quantity or one not known. (Dividing by 1000
/// is exact where multiplying by 0.001 is not.)
pub fn divisor(quantity: Quantity, unit: &str) -> Option<f64> {
    let u = normalised(unit);
    let metre = |u: &str| spells(u, "meter", 4) || spells(u, "metre", 4);
    match quantity {
        Quantity::Length => match u.as_str() {
            "mm" => Some(1e3),
            "cm" => Some(1e2),
            "m" => Some(1.0),
            "in" | "inch" | "inches" => Some(1.0 / 0.0254),
            _ if u.strip_prefix("milli").is_some_and(metre) => Some(1e3),
            _ if u.strip_prefix("centi").is_some_and(metre) => Some(1e2),
            _ if metre(&u) || u == "met" => Some(1.0),
            _ => None,
        },
        Quantity::Force => match u.as_str() {
            "n" | "nt" | "newton" | "newtons" => Some(1.0),
            "kn" | "kilonewton" | "kilonewtons" => Some(1e-3),
            _ => None,
        },
        Quantity::Moment => {
            // `Nt` is an old Vicon spelling of the newton (`Ntmm`).
            let rest = u
                .strip_prefix("newton")
                .or_else(|| u.strip_prefix("nt"))
                .or_else(|| u.strip_prefix('n'))?;
            match rest {
                "mm" => Some(1e3),
                "m" => Some(1.0),
                _ if rest.strip_prefix("milli").is_some_and(metre) => Some(1e3),
                _ if metre(rest) || rest == "met" || rest == "me" => Some(1.0),
                _ => None,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_common_spelling_is_mapped_and_the_rest_refused() {
        use Quantity::*;
        for (q, u, d) in [
            (Length, "mm", 1e3),
            (Length, " MM\0\0", 1e3),
            (Length, "millimeters", 1e3),
            (Length, "cm", 1e2),
            (Length, "m", 1.0),
            (Length, "meter", 1.0),
            (Length, "metres", 1.0),
            (Length, "mete", 1.0),
            (Length, "in", 1.0 / 0.0254),
            (Length, "inches", 1.0 / 0.0254),
            (Force, "N", 1.0),
            (Force, "kN", 1e-3),
            (Force, "Newtons", 1.0),
            (Force, "nt", 1.0),
            (Moment, "ntmm", 1e3),
            (Moment, "Ntm", 1.0),
            (Moment, "Nmm", 1e3),
            (Moment, "N.mm", 1e3),
            (Moment, "N·mm", 1e3),
            (Moment, "N*mm", 1e3),
            (Moment, "N-mm", 1e3),
            (Moment, "Newton-millimeter", 1e3),
            (Moment, "Nm", 1.0),
            (Moment, "N.m", 1.0),
            (Moment, "N-m", 1.0),
            (Moment, "N m", 1.0),
            (Moment, "Newton-meter", 1.0),
            (Moment, "Newton meters", 1.0),
            (Moment, "Nmete", 1.0),
        ] {
            assert_eq!(divisor(q, u), Some(d), "{q:?} {u}");
        }
        for (q, u) in [
            (Length, ""),
            (Length, "ft"),
            (Length, "N"),
            (Length, "mmm"),
            (Force, "lbf"),
            (Force, "Nm"),
            (Moment, "N"),
            (Moment, "V"),
            (Moment, "lbf-in"),
            (Moment, "Nmmm"),
        ] {
            assert_eq!(divisor(q, u), None, "{q:?} {u}");
        }
    }
}
