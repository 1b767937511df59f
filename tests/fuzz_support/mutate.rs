//! The mutations: of TOML values and structure (parsed, changed, written back), of CSV and
//! `.sto` cells, rows, headers and separators, and of raw bytes (truncation, insertion, flips,
//! non-UTF-8). `harsh` mutations aim at the validation (NaN, ±inf, wrong types, missing keys);
//! `mild` ones rescale numbers so that many cases get past it into the computation.

use super::rng::Rng;

/// Values that break naive validation.
const HOSTILE_FLOATS: &[f64] = &[
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -0.0,
    -1.0,
    1.0,
    1e308,
    -1e308,
    1e-308,
    5e-324,
    1e9,
    1e-9,
    0.5,
    2.0,
];

const HOSTILE_CELLS: &[&str] = &[
    "nan", "NaN", "inf", "-inf", "", " ", "abc", "1e999", "-1e999", "1e-320", "0", "-0", "-1",
    "1e308", "0x10", "1,5", "\"1\"", "1.0.0", "--1", "+", "∞", "١",
];

/// A rescaled copy of `x`: ×10^k, k uniform in [-spread, spread], sometimes negated.
fn rescale(rng: &mut Rng, x: f64, spread: f64) -> f64 {
    let k = (2.0 * rng.unit() - 1.0) * spread;
    let sign = if rng.chance(0.1) { -1.0 } else { 1.0 };
    sign * x * 10f64.powf(k)
}

/// Where a value sits in a TOML document.
#[derive(Clone, Debug)]
enum Step {
    Key(String),
    Index(usize),
}

fn paths(value: &toml::Value, prefix: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match value {
        toml::Value::Table(table) => {
            for (key, child) in table {
                prefix.push(Step::Key(key.clone()));
                out.push(prefix.clone());
                paths(child, prefix, out);
                prefix.pop();
            }
        }
        toml::Value::Array(items) => {
            for (i, child) in items.iter().enumerate() {
                prefix.push(Step::Index(i));
                out.push(prefix.clone());
                paths(child, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

/// The container holding the last step of `path`, and that step.
fn parent<'a>(root: &'a mut toml::Value, path: &[Step]) -> Option<&'a mut toml::Value> {
    let mut node = root;
    for step in &path[..path.len() - 1] {
        node = match (node, step) {
            (toml::Value::Table(t), Step::Key(k)) => t.get_mut(k)?,
            (toml::Value::Array(a), Step::Index(i)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(node)
}

fn slot<'a>(container: &'a mut toml::Value, step: &Step) -> Option<&'a mut toml::Value> {
    match (container, step) {
        (toml::Value::Table(t), Step::Key(k)) => t.get_mut(k),
        (toml::Value::Array(a), Step::Index(i)) => a.get_mut(*i),
        _ => None,
    }
}

fn hostile_value(rng: &mut Rng, old: &toml::Value) -> toml::Value {
    use toml::Value as V;
    match rng.below(12) {
        0..=4 => V::Float(*rng.pick(HOSTILE_FLOATS)),
        5 => V::Integer(*rng.pick(&[0, -1, 1, 2, i64::MAX, i64::MIN, 1_000_000_000, 3])),
        6 => V::String(
            rng.pick(&["", "x", "nan", "1.0", "hermite-simpson", "ü\u{0}"])
                .to_string(),
        ),
        7 => V::Boolean(rng.chance(0.5)),
        8 => V::Array(match rng.below(3) {
            0 => vec![],
            1 => vec![V::Float(1.0), V::Float(f64::NAN)],
            _ => vec![old.clone(), old.clone()],
        }),
        9 => V::Table(toml::Table::new()),
        // Same type, other magnitude.
        _ => match old {
            V::Float(x) => V::Float(rescale(rng, *x, 12.0)),
            V::Integer(n) => V::Integer(match rng.below(4) {
                0 => n.saturating_mul(1000),
                1 => -n,
                2 => 0,
                _ => n / 2,
            }),
            V::Array(items) if !items.is_empty() => {
                let mut items = items.clone();
                items.truncate(rng.below(items.len()));
                V::Array(items)
            }
            other => other.clone(),
        },
    }
}

fn mild_value(rng: &mut Rng, old: &toml::Value) -> Option<toml::Value> {
    use toml::Value as V;
    match old {
        V::Float(x) => Some(V::Float(rescale(rng, *x, 1.5))),
        V::Integer(n) => Some(V::Integer(
            ((*n as f64) * 10f64.powf(rng.unit() * 2.0 - 1.0)) as i64,
        )),
        _ => None,
    }
}

/// Applies one structural or value mutation to a parsed document; returns what it did.
fn mutate_tree(rng: &mut Rng, root: &mut toml::Value, harsh: bool) -> Option<String> {
    let mut all = Vec::new();
    paths(root, &mut Vec::new(), &mut all);
    if all.is_empty() {
        return None;
    }
    let path = rng.pick(&all).clone();
    let shown = path
        .iter()
        .map(|s| match s {
            Step::Key(k) => k.clone(),
            Step::Index(i) => format!("[{i}]"),
        })
        .collect::<Vec<_>>()
        .join(".");
    let step = path.last()?.clone();
    let container = parent(root, &path)?;
    if !harsh {
        let old = slot(container, &step)?;
        let new = mild_value(rng, old)?;
        *old = new;
        return Some(format!("rescaled {shown}"));
    }
    match rng.below(10) {
        0 => {
            match (container, &step) {
                (toml::Value::Table(t), Step::Key(k)) => {
                    t.remove(k);
                }
                (toml::Value::Array(a), Step::Index(i)) => {
                    a.remove(*i);
                }
                _ => return None,
            }
            Some(format!("deleted {shown}"))
        }
        1 => {
            // Duplicate: an array element (e.g. a [[muscles]] table) or a key under a new name.
            match (container, &step) {
                (toml::Value::Table(t), Step::Key(k)) => {
                    let copy = t.get(k)?.clone();
                    t.insert(format!("{k}_copy"), copy);
                }
                (toml::Value::Array(a), Step::Index(i)) => {
                    let copy = a[*i].clone();
                    let times = if rng.chance(0.2) { 30 } else { 1 };
                    for _ in 0..times {
                        a.insert(*i, copy.clone());
                    }
                }
                _ => return None,
            }
            Some(format!("duplicated {shown}"))
        }
        2 => {
            // Swap two elements of the array holding it, or reverse it.
            let toml::Value::Array(a) = container else {
                return None;
            };
            if rng.chance(0.5) {
                a.reverse();
            } else {
                let (i, j) = (rng.below(a.len()), rng.below(a.len()));
                a.swap(i, j);
            }
            Some(format!("reordered the array of {shown}"))
        }
        _ => {
            let old = slot(container, &step)?;
            let new = hostile_value(rng, old);
            *old = new;
            Some(format!("{shown} = {}", shown_value(old)))
        }
    }
}

fn shown_value(value: &toml::Value) -> String {
    let text = value.to_string();
    text.chars().take(60).collect()
}

/// Text-level mutations of any input: lines deleted, duplicated (duplicate keys), swapped;
/// truncation; a byte flipped or inserted (non-UTF-8, NUL, quotes, brackets).
pub fn mutate_bytes(rng: &mut Rng, bytes: &mut Vec<u8>) -> String {
    let lines = |b: &[u8]| -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        let mut start = 0;
        for (i, &c) in b.iter().enumerate() {
            if c == b'\n' {
                out.push((start, i + 1));
                start = i + 1;
            }
        }
        if start < b.len() {
            out.push((start, b.len()));
        }
        out
    };
    let spans = lines(bytes);
    match rng.below(8) {
        0 if !bytes.is_empty() => {
            let at = rng.below(bytes.len());
            bytes.truncate(at);
            format!("truncated at byte {at}")
        }
        1 if !spans.is_empty() => {
            let (a, b) = *rng.pick(&spans);
            bytes.drain(a..b);
            format!("deleted bytes {a}..{b} (a line)")
        }
        2 if !spans.is_empty() => {
            let (a, b) = *rng.pick(&spans);
            let line = bytes[a..b].to_vec();
            bytes.splice(b..b, line);
            format!("duplicated the line at bytes {a}..{b}")
        }
        3 if spans.len() > 1 => {
            let mut chosen = [*rng.pick(&spans), *rng.pick(&spans)];
            chosen.sort();
            let [(a, b), (c, d)] = chosen;
            if b > c {
                return "swapped a line with itself".into();
            }
            let mut out = bytes[..a].to_vec();
            out.extend_from_slice(&bytes[c..d]);
            out.extend_from_slice(&bytes[b..c]);
            out.extend_from_slice(&bytes[a..b]);
            out.extend_from_slice(&bytes[d..]);
            *bytes = out;
            format!("swapped the lines at bytes {a} and {c}")
        }
        4 if !bytes.is_empty() => {
            let at = rng.below(bytes.len());
            let bit = rng.below(8);
            bytes[at] ^= 1 << bit;
            format!("flipped bit {bit} of byte {at}")
        }
        _ => {
            let at = rng.below(bytes.len() + 1);
            const INSERTS: [&[u8]; 15] = [
                &[0xff],
                &[0xc3],
                &[0],
                b"\"",
                b"[",
                b"]]\n",
                b"=",
                b"\n",
                b"\r\n",
                b",",
                b"\t",
                b"#",
                b"\xef\xbb\xbf",
                b"\n[muscle]\n",
                b"9999999999999999999999",
            ];
            let insert = rng.pick(&INSERTS);
            bytes.splice(at..at, insert.iter().copied());
            format!("inserted {insert:?} at byte {at}")
        }
    }
}

/// A mutated TOML document: 1–3 mutations of the parsed tree (harsh or mild), sometimes a
/// text-level one as well. Returns the bytes and what was done.
pub fn mutate_toml(rng: &mut Rng, text: &str, harsh: bool) -> (Vec<u8>, Vec<String>) {
    let mut done = Vec::new();
    let mut bytes = text.as_bytes().to_vec();
    if let Ok(table) = text.parse::<toml::Table>() {
        let mut root = toml::Value::Table(table);
        for _ in 0..1 + rng.below(3) {
            let harsh_one = harsh && rng.chance(0.85);
            if let Some(what) = mutate_tree(rng, &mut root, harsh_one) {
                done.push(what);
            }
        }
        if let toml::Value::Table(table) = &root {
            if let Ok(written) = toml::to_string(table) {
                bytes = written.into_bytes();
            }
        }
    }
    if harsh && (done.is_empty() || rng.chance(0.25)) {
        done.push(mutate_bytes(rng, &mut bytes));
    }
    (bytes, done)
}

/// The separator of a delimited table: tab if its header line has one, else a comma.
fn separator(lines: &[String]) -> char {
    if lines.iter().any(|l| l.contains('\t')) {
        '\t'
    } else {
        ','
    }
}

/// A mutated CSV or `.sto` table: cells, rows, columns, headers, separators, line ends, then
/// sometimes bytes. `mild` rescales numeric cells only.
pub fn mutate_table(rng: &mut Rng, text: &str, harsh: bool) -> (Vec<u8>, Vec<String>) {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut done = Vec::new();
    if lines.is_empty() {
        lines.push(String::new());
    }
    let sep = separator(&lines);
    let sep_str = sep.to_string();
    let data: Vec<usize> = (0..lines.len())
        .filter(|&i| !lines[i].starts_with('#') && lines[i].contains(sep))
        .collect();
    for _ in 0..1 + rng.below(3) {
        if data.is_empty() {
            break;
        }
        let row = *rng.pick(&data);
        let mut cells: Vec<String> = lines[row].split(sep).map(str::to_string).collect();
        let col = rng.below(cells.len());
        if !harsh || rng.chance(0.4) {
            if let Ok(x) = cells[col].trim().parse::<f64>() {
                cells[col] = format!("{}", rescale(rng, x, if harsh { 10.0 } else { 0.3 }));
                lines[row] = cells.join(&sep_str);
                done.push(format!("rescaled line {} cell {col}", row + 1));
            }
            continue;
        }
        match rng.below(11) {
            0 => {
                cells[col] = rng.pick(HOSTILE_CELLS).to_string();
                lines[row] = cells.join(&sep_str);
                done.push(format!("line {} cell {col} = {:?}", row + 1, cells[col]));
            }
            1 => {
                lines.remove(row);
                done.push(format!("deleted line {}", row + 1));
                break;
            }
            2 => {
                let copy = lines[row].clone();
                let times = if rng.chance(0.1) { 200 } else { 1 };
                for _ in 0..times {
                    lines.insert(row, copy.clone());
                }
                done.push(format!("duplicated line {} ×{times}", row + 1));
                break;
            }
            3 => {
                let other = *rng.pick(&data);
                lines.swap(row, other);
                done.push(format!("swapped lines {} and {}", row + 1, other + 1));
            }
            4 => {
                for &r in &data {
                    let mut c: Vec<&str> = lines[r].split(sep).collect();
                    if col < c.len() {
                        c.remove(col);
                    }
                    lines[r] = c.join(&sep_str);
                }
                done.push(format!("deleted column {col}"));
                break;
            }
            5 => {
                cells.push(rng.pick(HOSTILE_CELLS).to_string());
                lines[row] = cells.join(&sep_str);
                done.push(format!("extra cell on line {}", row + 1));
            }
            6 => {
                cells.truncate(col);
                lines[row] = cells.join(&sep_str);
                done.push(format!("line {} cut to {col} cells", row + 1));
            }
            7 => {
                let other = rng.pick(&[";", "\t", ",", " ", "|"]).to_string();
                for line in lines.iter_mut() {
                    *line = line.replace(sep, &other);
                }
                done.push(format!("separator {sep:?} → {other:?}"));
                break;
            }
            8 => {
                let header = data[0];
                let mut h: Vec<String> = lines[header].split(sep).map(str::to_string).collect();
                let c = rng.below(h.len());
                h[c] = rng
                    .pick(&[
                        "", "velocity", "force", "time", "force_N", "x y", "velocity",
                    ])
                    .to_string();
                lines[header] = h.join(&sep_str);
                done.push(format!("header cell {c} = {:?}", h[c]));
            }
            9 => {
                let at = rng.below(lines.len() + 1);
                let line = rng.pick(&["", "# comment", "#", "endheader", ",,,", "\u{feff}x"]);
                lines.insert(at, line.to_string());
                done.push(format!("inserted {line:?} as line {}", at + 1));
                break;
            }
            _ => {
                let mut order: Vec<usize> = data[1..].to_vec();
                for i in (1..order.len()).rev() {
                    order.swap(i, rng.below(i + 1));
                }
                let shuffled: Vec<String> = order.iter().map(|&i| lines[i].clone()).collect();
                for (&i, line) in data[1..].iter().zip(shuffled) {
                    lines[i] = line;
                }
                done.push("shuffled the rows".into());
                break;
            }
        }
    }
    let ending = if harsh && rng.chance(0.05) {
        "\r\n"
    } else {
        "\n"
    };
    let mut bytes = lines.join(ending).into_bytes();
    if !(harsh && rng.chance(0.05)) {
        bytes.extend_from_slice(ending.as_bytes());
    }
    if harsh && (done.is_empty() || rng.chance(0.2)) {
        done.push(mutate_bytes(rng, &mut bytes));
    }
    (bytes, done)
}

/// The byte spans of the text of every element of an XML document that holds text (between a
/// `>` and the next `<`, not only whitespace).
fn element_texts(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut start = None;
    for (i, &c) in bytes.iter().enumerate() {
        match c {
            b'>' => start = Some(i + 1),
            b'<' => {
                if let Some(a) = start.take() {
                    if bytes[a..i].iter().any(|b| !b.is_ascii_whitespace()) {
                        spans.push((a, i));
                    }
                }
            }
            _ => {}
        }
    }
    spans
}

/// The byte span of the element whose start tag begins at `start` (`<name…`), through its
/// end tag (nested elements of the same name counted), or `None` if it has none.
pub fn element_block(text: &str, start: usize) -> Option<(usize, usize)> {
    let rest = &text[start + 1..];
    let name_len = rest.find(|c: char| c.is_whitespace() || c == '>' || c == '/')?;
    let name = &rest[..name_len];
    let open_end = start + text[start..].find('>')?;
    if text[..open_end].ends_with('/') {
        return Some((start, open_end + 1));
    }
    let (open, close) = (format!("<{name}"), format!("</{name}>"));
    let mut depth = 1;
    let mut at = open_end + 1;
    while depth > 0 {
        let next_close = at + text[at..].find(&close)?;
        let next_open = text[at..next_close]
            .match_indices(&open)
            .map(|(i, _)| at + i)
            .find(|&i| {
                let after = text.as_bytes().get(i + open.len()).copied();
                matches!(after, Some(b' ' | b'>' | b'\t' | b'\n' | b'/'))
            });
        match next_open {
            Some(i) => {
                depth += 1;
                at = i + open.len();
            }
            None => {
                depth -= 1;
                at = next_close + close.len();
            }
        }
    }
    Some((start, at))
}

/// A mutated XML document (an OpenSim model or path set): 1–3 changes to the text of elements
/// (a hostile cell, a rescaled number, a token of a list dropped or repeated: a polynomial's
/// coefficients or coordinates) or to whole elements (one deleted or duplicated: a muscle, a
/// path, a joint, a property given twice), sometimes a text-level mutation as well.
pub fn mutate_xml(rng: &mut Rng, text: &str) -> (Vec<u8>, Vec<String>) {
    let mut text = text.to_string();
    let mut done = Vec::new();
    for _ in 0..1 + rng.below(3) {
        if rng.chance(0.3) {
            let starts: Vec<usize> = text
                .match_indices('<')
                .map(|(i, _)| i)
                .filter(|&i| {
                    let next = text.as_bytes().get(i + 1).copied();
                    next.is_some_and(|c| c.is_ascii_alphabetic())
                })
                .collect();
            if starts.is_empty() {
                continue;
            }
            let Some((a, b)) = element_block(&text, *rng.pick(&starts)) else {
                continue;
            };
            let head: String = text[a..b].chars().take(40).collect();
            if rng.chance(0.5) {
                text.replace_range(a..b, "");
                done.push(format!("deleted the element at byte {a} ({head:?}…)"));
            } else {
                let copy = text[a..b].to_string();
                text.insert_str(b, &copy);
                done.push(format!("duplicated the element at byte {a} ({head:?}…)"));
            }
            continue;
        }
        let spans = element_texts(&text);
        if spans.is_empty() {
            break;
        }
        let (a, b) = *rng.pick(&spans);
        let old = text[a..b].to_string();
        let tokens: Vec<&str> = old.split_whitespace().collect();
        let new = match rng.below(4) {
            0 => rng.pick(HOSTILE_CELLS).to_string(),
            1 => tokens
                .iter()
                .map(|t| match t.parse::<f64>() {
                    Ok(x) if rng.chance(0.5) => format!("{}", rescale(rng, x, 10.0)),
                    _ => t.to_string(),
                })
                .collect::<Vec<_>>()
                .join(" "),
            2 if tokens.len() > 1 => {
                let drop = rng.below(tokens.len());
                let kept: Vec<&str> = (0..tokens.len())
                    .filter(|&i| i != drop)
                    .map(|i| tokens[i])
                    .collect();
                kept.join(" ")
            }
            _ => {
                let repeat = *rng.pick(&tokens);
                format!("{old} {repeat}")
            }
        };
        let shown: String = new.chars().take(40).collect();
        done.push(format!("element text at byte {a} set to {shown:?}"));
        text.replace_range(a..b, &new);
    }
    let mut bytes = text.into_bytes();
    if rng.chance(0.25) {
        done.push(mutate_bytes(rng, &mut bytes));
    }
    (bytes, done)
}
