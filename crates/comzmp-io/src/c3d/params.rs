//! The C3D parameter section: groups and typed, dimensioned parameters.

use super::Processor;

/// The data of one parameter, as stored.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamData {
    /// Characters (type -1).
    Char(Vec<u8>),
    /// Bytes (type 1).
    Byte(Vec<u8>),
    /// 16-bit integers (type 2).
    Int(Vec<i16>),
    /// 32-bit floats (type 4).
    Float(Vec<f32>),
}

/// One parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Group name (upper case).
    pub group: String,
    /// Parameter name (upper case).
    pub name: String,
    /// Dimensions, first varying fastest.
    pub dims: Vec<usize>,
    /// The values.
    pub data: ParamData,
    /// Description.
    pub description: String,
}

impl Parameter {
    /// The values as integers (floats rounded toward zero), or `None` for characters.
    pub fn ints(&self) -> Option<Vec<i64>> {
        match &self.data {
            ParamData::Int(v) => Some(v.iter().map(|&x| x as i64).collect()),
            ParamData::Byte(v) => Some(v.iter().map(|&x| x as i64).collect()),
            ParamData::Float(v) => Some(v.iter().map(|&x| x as i64).collect()),
            ParamData::Char(_) => None,
        }
    }
    /// The values as floats, or `None` for characters.
    pub fn floats(&self) -> Option<Vec<f64>> {
        match &self.data {
            ParamData::Int(v) => Some(v.iter().map(|&x| x as f64).collect()),
            ParamData::Byte(v) => Some(v.iter().map(|&x| x as f64).collect()),
            ParamData::Float(v) => Some(v.iter().map(|&x| x as f64).collect()),
            ParamData::Char(_) => None,
        }
    }
    /// The values as strings: a character array of dimensions `[len, n...]` gives `n...` strings,
    /// trailing blanks trimmed.
    pub fn strings(&self) -> Option<Vec<String>> {
        self.strings_at_most(usize::MAX)
    }
    /// The first `n` of [`Parameter::strings`] (without making the others).
    fn strings_at_most(&self, n: usize) -> Option<Vec<String>> {
        let ParamData::Char(bytes) = &self.data else {
            return None;
        };
        if self.dims.len() <= 1 {
            return Some(if n == 0 {
                vec![]
            } else {
                vec![char_string(bytes)]
            });
        }
        let len = self.dims[0].max(1);
        Some(bytes.chunks(len).take(n).map(char_string).collect())
    }
    /// The first of [`Parameter::strings`] (without making the others).
    pub fn first_string(&self) -> Option<String> {
        let ParamData::Char(bytes) = &self.data else {
            return None;
        };
        if self.dims.len() <= 1 {
            return Some(char_string(bytes));
        }
        bytes.chunks(self.dims[0].max(1)).next().map(char_string)
    }
    /// The first of [`Parameter::ints`].
    pub fn first_int(&self) -> Option<i64> {
        self.int_at(0)
    }
    /// The first of [`Parameter::floats`].
    pub fn first_float(&self) -> Option<f64> {
        self.float_at(0)
    }
    /// Value `i` of [`Parameter::ints`] (without making the others).
    pub fn int_at(&self, i: usize) -> Option<i64> {
        // Through the float: every stored number is exact as f64 (16-bit integers, bytes, f32),
        // and f64 to i64 rounds toward zero and saturates as f32 to i64 does.
        self.float_at(i).map(|x| x as i64)
    }
    /// Value `i` of [`Parameter::floats`] (without making the others).
    pub fn float_at(&self, i: usize) -> Option<f64> {
        match &self.data {
            ParamData::Int(v) => v.get(i).map(|&x| x as f64),
            ParamData::Byte(v) => v.get(i).map(|&x| x as f64),
            ParamData::Float(v) => v.get(i).map(|&x| x as f64),
            ParamData::Char(_) => None,
        }
    }
    /// How many values [`Parameter::ints`] and [`Parameter::floats`] have (`None` for
    /// characters), without making them.
    pub fn n_numbers(&self) -> Option<usize> {
        match &self.data {
            ParamData::Int(v) => Some(v.len()),
            ParamData::Byte(v) => Some(v.len()),
            ParamData::Float(v) => Some(v.len()),
            ParamData::Char(_) => None,
        }
    }
}

/// One string of a character parameter: trailing blanks and NULs (single bytes in UTF-8) trimmed
/// as bytes, then one copy (the lossy conversion only where the bytes are not UTF-8).
fn char_string(b: &[u8]) -> String {
    let end = b
        .iter()
        .rposition(|&c| c != 0 && c != b' ')
        .map_or(0, |i| i + 1);
    let b = &b[..end];
    match std::str::from_utf8(b) {
        Ok(s) => s.to_owned(),
        Err(_) => String::from_utf8_lossy(b).into_owned(),
    }
}

/// All parameters of a file, in file order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Parameters {
    /// Groups: (id, name, description); ids are 1 to 128.
    pub groups: Vec<(u8, String, String)>,
    /// Parameters.
    pub list: Vec<Parameter>,
}

impl Parameters {
    /// A parameter by group and name (case-insensitive).
    pub fn get(&self, group: &str, name: &str) -> Option<&Parameter> {
        // The name first: most names differ in length from the one sought, and a group's
        // parameters all match its name (a read makes some sixty lookups, a plate a dozen).
        self.list
            .iter()
            .find(|p| p.name.eq_ignore_ascii_case(name) && p.group.eq_ignore_ascii_case(group))
    }
    /// Integers of a parameter.
    pub fn ints(&self, group: &str, name: &str) -> Option<Vec<i64>> {
        self.get(group, name).and_then(Parameter::ints)
    }
    /// Floats of a parameter.
    pub fn floats(&self, group: &str, name: &str) -> Option<Vec<f64>> {
        self.get(group, name).and_then(Parameter::floats)
    }
    /// Strings of a parameter.
    pub fn strings(&self, group: &str, name: &str) -> Option<Vec<String>> {
        self.get(group, name).and_then(Parameter::strings)
    }
    /// Strings of `NAME`, `NAME2`, `NAME3`, ... concatenated (for label lists over 255 entries),
    /// up to the first number missing (at most `NAME99`); each the first parameter of its name,
    /// as [`Parameters::get`] finds it.
    pub fn strings_continued(&self, group: &str, name: &str) -> Vec<String> {
        self.strings_continued_at_most(group, name, usize::MAX)
    }
    /// The first `n` of [`Parameters::strings_continued`] (without making the others: a file's
    /// label lists often have room for more points and channels than it uses).
    pub fn strings_continued_at_most(&self, group: &str, name: &str, n: usize) -> Vec<String> {
        // One pass over the parameters for every part (a lookup a part scanned them all once
        // more for the part that is missing, at every list of every file).
        let mut parts: [Option<&Parameter>; 100] = [None; 100];
        for p in &self.list {
            let (Some(head), Some(tail)) = (p.name.get(..name.len()), p.name.get(name.len()..))
            else {
                continue;
            };
            if !head.eq_ignore_ascii_case(name) || !p.group.eq_ignore_ascii_case(group) {
                continue;
            }
            // `NAME` is part 1; `NAME<k>` part k for k written without leading zeros.
            let k = match tail {
                "" => Some(1),
                t if !t.starts_with('0') && t.bytes().all(|b| b.is_ascii_digit()) => {
                    t.parse::<usize>().ok().filter(|k| (2..100).contains(k))
                }
                _ => None,
            };
            if let Some(slot) = k.and_then(|k| parts.get_mut(k)) {
                slot.get_or_insert(p);
            }
        }
        let mut out = parts[1]
            .and_then(|p| p.strings_at_most(n))
            .unwrap_or_default();
        for part in &parts[2..] {
            if out.len() >= n {
                break;
            }
            match part.and_then(|p| p.strings_at_most(n - out.len())) {
                Some(more) => out.extend(more),
                None => break,
            }
        }
        out
    }
    /// The first integer of a parameter.
    pub fn int(&self, group: &str, name: &str) -> Option<i64> {
        self.get(group, name).and_then(Parameter::first_int)
    }
    /// The first float of a parameter.
    pub fn float(&self, group: &str, name: &str) -> Option<f64> {
        self.get(group, name).and_then(Parameter::first_float)
    }
    /// The first string of a parameter.
    pub fn string(&self, group: &str, name: &str) -> Option<String> {
        self.get(group, name).and_then(Parameter::first_string)
    }
}

/// Parse the parameter records from `bytes` (the section after its 4-byte header). Returns the
/// parameters and any warnings; errors only on records that cannot be delimited.
pub(crate) fn parse(bytes: &[u8], proc: Processor) -> Result<(Parameters, Vec<String>), String> {
    let mut groups: Vec<(u8, String, String)> = Vec::new();
    let mut raw: Vec<(u8, Parameter)> = Vec::new();
    let mut warnings = Vec::new();
    let mut p = 0usize;
    let get = |at: usize, n: usize| -> Result<&[u8], String> {
        bytes
            .get(at..at.checked_add(n).ok_or("offset overflow")?)
            .ok_or_else(|| format!("parameter record at byte {at} runs past the end of the file"))
    };
    for _ in 0..100_000 {
        if p + 2 > bytes.len() {
            break;
        }
        let nchar = bytes[p] as i8;
        if nchar == 0 {
            break;
        }
        let id = bytes[p + 1] as i8;
        let len = nchar.unsigned_abs() as usize;
        let name = String::from_utf8_lossy(get(p + 2, len)?)
            .trim()
            .to_ascii_uppercase();
        let off_at = p + 2 + len;
        let o = get(off_at, 2)?;
        let next = proc.u16([o[0], o[1]]) as usize;
        let mut q = off_at + 2;
        if id < 0 {
            let dl = get(q, 1)?[0] as usize;
            let desc = String::from_utf8_lossy(get(q + 1, dl).unwrap_or(&[]))
                .trim()
                .to_string();
            // A group's id is stored negated; -128 has no i8 negation, so take the magnitude.
            groups.push((id.unsigned_abs(), name, desc));
        } else if id > 0 {
            let head = get(q, 2)?;
            let ty = head[0] as i8;
            let ndims = head[1] as usize;
            q += 2;
            let dims: Vec<usize> = get(q, ndims)?.iter().map(|&d| d as usize).collect();
            q += ndims;
            let count = dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
            let size = ty.unsigned_abs() as usize;
            let nbytes = count
                .and_then(|c| c.checked_mul(size))
                .ok_or_else(|| format!("parameter {name}: dimensions overflow"))?;
            let data_bytes = get(q, nbytes).map_err(|_| {
                format!("parameter {name}: its {nbytes} bytes of data run past the end")
            })?;
            let data = match ty {
                -1 => ParamData::Char(data_bytes.to_vec()),
                1 => ParamData::Byte(data_bytes.to_vec()),
                2 => ParamData::Int(
                    data_bytes
                        .chunks_exact(2)
                        .map(|c| proc.i16([c[0], c[1]]))
                        .collect(),
                ),
                4 => ParamData::Float(
                    data_bytes
                        .chunks_exact(4)
                        .map(|c| proc.f32([c[0], c[1], c[2], c[3]]))
                        .collect(),
                ),
                other => {
                    warnings.push(format!(
                        "parameter {name} has unknown type {other}; skipped"
                    ));
                    ParamData::Byte(Vec::new())
                }
            };
            q += nbytes;
            let dl = get(q, 1).map(|b| b[0] as usize).unwrap_or(0);
            let desc = String::from_utf8_lossy(get(q + 1, dl).unwrap_or(&[]))
                .trim()
                .to_string();
            raw.push((
                id.unsigned_abs(),
                Parameter {
                    group: String::new(),
                    name,
                    dims,
                    data,
                    description: desc,
                },
            ));
        }
        if next == 0 {
            break;
        }
        p = off_at + next;
    }
    let list = raw
        .into_iter()
        .map(|(id, mut par)| {
            par.group = groups
                .iter()
                .find(|g| g.0 == id)
                .map(|g| g.1.clone())
                .unwrap_or_else(|| format!("GROUP{id}"));
            par
        })
        .collect();
    Ok((Parameters { groups, list }, warnings))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(group: &str, name: &str, values: &[&str]) -> Parameter {
        let len = values.iter().map(|v| v.len()).max().unwrap_or(0).max(1);
        let mut bytes = Vec::new();
        for v in values {
            bytes.extend(v.bytes());
            bytes.extend(std::iter::repeat_n(b' ', len - v.len()));
        }
        Parameter {
            group: group.into(),
            name: name.into(),
            dims: vec![len, values.len()],
            data: ParamData::Char(bytes),
            description: String::new(),
        }
    }

    #[test]
    fn the_first_value_is_the_first_of_all_the_values() {
        // Random parameters of every type and shape (empty ones, one-dimensional and
        // multi-dimensional characters, blanks, bytes that are not UTF-8).
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..2000 {
            let ndims = rng.random_range(0..4);
            let dims: Vec<usize> = (0..ndims).map(|_| rng.random_range(0..4)).collect();
            let n: usize = dims.iter().product();
            let data = match rng.random_range(0..4) {
                0 => ParamData::Char(
                    (0..n)
                        .map(|_| {
                            *[b' ', 0, b'a', b'Z', 0xff, 0xc3]
                                .get(rng.random_range(0..6))
                                .unwrap()
                        })
                        .collect(),
                ),
                1 => ParamData::Byte((0..n).map(|_| rng.random()).collect()),
                2 => ParamData::Int((0..n).map(|_| rng.random()).collect()),
                _ => ParamData::Float((0..n).map(|_| f32::from_bits(rng.random())).collect()),
            };
            let p = Parameter {
                group: "G".into(),
                name: "P".into(),
                dims,
                data,
                description: String::new(),
            };
            assert_eq!(p.first_int(), p.ints().and_then(|v| v.first().copied()));
            assert_eq!(
                p.first_float().map(f64::to_bits),
                p.floats().and_then(|v| v.first().map(|x| x.to_bits()))
            );
            assert_eq!(
                p.first_string(),
                p.strings().and_then(|v| v.into_iter().next())
            );
            // Every value in place, and the count, as the lists have them (past the end none).
            assert_eq!(p.n_numbers(), p.ints().map(|v| v.len()));
            for i in 0..p.n_numbers().unwrap_or(0) + 2 {
                assert_eq!(p.int_at(i), p.ints().and_then(|v| v.get(i).copied()));
                assert_eq!(
                    p.float_at(i).map(f64::to_bits),
                    p.floats().and_then(|v| v.get(i).map(|x| x.to_bits()))
                );
            }
        }
    }

    #[test]
    fn a_lookup_finds_the_first_parameter_of_that_group_and_name_in_any_case() {
        // Random lists where names repeat across groups and within one, in mixed case; each
        // lookup against the definition (the first parameter whose group and name both match
        // ignoring ASCII case).
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        // The words are ASCII: their Unicode lower case is their ASCII lower case.
        let same = |a: &str, b: &str| a.to_lowercase() == b.to_lowercase();
        let words = [
            "POINT", "point", "Used", "USED", "RATE", "ANALOG", "analog", "SCALE", "US",
        ];
        for _ in 0..500 {
            let list: Vec<Parameter> = (0..rng.random_range(0..12))
                .map(|k| Parameter {
                    group: words[rng.random_range(0..words.len())].into(),
                    name: words[rng.random_range(0..words.len())].into(),
                    dims: vec![],
                    data: ParamData::Int(vec![k]),
                    description: String::new(),
                })
                .collect();
            let prm = Parameters {
                groups: vec![],
                list,
            };
            for group in words {
                for name in words {
                    let expected = prm
                        .list
                        .iter()
                        .position(|p| same(&p.group, group) && same(&p.name, name));
                    let found = prm.get(group, name).map(|p| p.first_int());
                    assert_eq!(found, expected.map(|k| Some(k as i64)), "{group}:{name}");
                }
            }
        }
    }

    #[test]
    fn strings_lose_trailing_blanks_and_nuls_and_keep_the_rest() {
        let p = Parameter {
            group: "POINT".into(),
            name: "LABELS".into(),
            dims: vec![5, 4],
            // Trailing blanks and NULs go, inner ones stay; bytes that are not UTF-8 become U+FFFD.
            data: ParamData::Char(b"a b  \0\0\0\0\0\xffx\xff \0    ".to_vec()),
            description: String::new(),
        };
        assert_eq!(p.strings().unwrap(), ["a b", "", "\u{fffd}x\u{fffd}", ""]);
    }

    #[test]
    fn continued_strings_are_the_parts_in_number_order_to_the_first_missing() {
        let list = vec![
            labels("POINT", "LABELS3", &["e"]),
            labels("POINT", "LABELS", &["a", "b"]),
            labels("ANALOG", "LABELS2", &["not this group"]),
            labels("POINT", "labels2", &["c", "d"]),
            // A second LABELS2: the first one counts, as `get` finds it.
            labels("POINT", "LABELS2", &["not the first"]),
            // Leading zeros and parts after a missing number are not parts.
            labels("POINT", "LABELS03", &["x"]),
            labels("POINT", "LABELS5", &["y"]),
            labels("POINT", "LABELSX", &["z"]),
            // A name with a multibyte character where the number would be.
            labels("POINT", "LABEL\u{e9}", &["w"]),
        ];
        let p = Parameters {
            groups: vec![],
            list,
        };
        assert_eq!(
            p.strings_continued("point", "labels"),
            ["a", "b", "c", "d", "e"]
        );
        assert_eq!(p.strings_continued("ANALOG", "LABELS"), ["not this group"]);
        assert!(p.strings_continued("POINT", "DESCRIPTIONS").is_empty());
        // The first n of them, whatever the parts' lengths (a one-dimensional part is one
        // string).
        let all = p.strings_continued("POINT", "LABELS");
        for n in 0..=all.len() + 2 {
            let first = p.strings_continued_at_most("POINT", "LABELS", n);
            assert_eq!(first, all[..n.min(all.len())], "{n}");
        }
        let mut one = p.clone();
        one.list[1].dims = vec![1];
        one.list[1].data = ParamData::Char(b"ab ".to_vec());
        assert_eq!(
            one.strings_continued("POINT", "LABELS"),
            ["ab", "c", "d", "e"]
        );
        assert!(
            one.strings_continued_at_most("POINT", "LABELS", 0)
                .is_empty()
        );
        assert_eq!(
            one.strings_continued_at_most("POINT", "LABELS", 2),
            ["ab", "c"]
        );
        // A part that is not characters ends the list.
        let mut p = p;
        p.list[0].data = ParamData::Int(vec![1]);
        assert_eq!(p.strings_continued("POINT", "LABELS"), ["a", "b", "c", "d"]);
    }
}
