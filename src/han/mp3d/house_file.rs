//! Matterport3D `house_segmentations/<scan>.house` (ASCII 1.1, Matterport `data_organization.md`).
//!
//! Only the lines a HAN house needs are interpreted: `H` (section counts), `R` regions, `P`
//! panoramas, `C` categories and `O` objects. As in Matterport's own reader (`mpview`), sections
//! come in header order and an entry's index is its position in its section; the first
//! `#portals` `P` lines are portals, the following ones panoramas. `L`, `S`, `V`, `I`, `E` lines
//! are counted and checked against the header but otherwise skipped.

use std::path::Path;

use super::{Mp3dError, region_label_name};

/// A region (`R` line).
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// Label code, e.g. `k`.
    pub code: String,
    /// Room name for the code, e.g. `kitchen`.
    pub name: &'static str,
    pub pos: [f32; 3],
}

/// A panorama (`P` line after the portals): viewpoint image id and its region, if any.
#[derive(Clone, Debug, PartialEq)]
pub struct Panorama {
    pub name: String,
    pub region: Option<u32>,
    pub pos: [f32; 3],
}

/// A category (`C` line).
#[derive(Clone, Debug, PartialEq)]
pub struct Category {
    pub mapping_index: i64,
    /// `category_mapping_name` with `#` read as a space.
    pub name: String,
    pub mpcat40_index: i64,
    pub mpcat40_name: String,
}

/// An object (`O` line).
#[derive(Clone, Debug, PartialEq)]
pub struct HouseObject {
    pub region: Option<u32>,
    pub category: Option<u32>,
    pub pos: [f32; 3],
}

/// The interpreted content of one `.house` file.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct HouseFile {
    pub name: String,
    pub regions: Vec<Region>,
    pub panoramas: Vec<Panorama>,
    pub categories: Vec<Category>,
    pub objects: Vec<HouseObject>,
}

struct Line<'a> {
    file: &'a Path,
    no: usize,
    tok: Vec<&'a str>,
}

impl Line<'_> {
    fn err(&self, problem: impl Into<String>, expected: impl Into<String>) -> Mp3dError {
        Mp3dError::HouseLine {
            file: self.file.to_path_buf(),
            line: self.no,
            problem: problem.into(),
            expected: expected.into(),
        }
    }

    fn need(&self, n: usize, format: &str) -> Result<(), Mp3dError> {
        if self.tok.len() < n {
            return Err(self.err(
                format!("`{}` line has {} fields", self.tok[0], self.tok.len()),
                format!("at least {n}: {format}"),
            ));
        }
        Ok(())
    }

    fn int(&self, i: usize, what: &str) -> Result<i64, Mp3dError> {
        self.tok[i].parse::<i64>().map_err(|_| {
            self.err(
                format!("field {i} ({what}) is `{}`", self.tok[i]),
                "an integer",
            )
        })
    }

    fn float(&self, i: usize, what: &str) -> Result<f32, Mp3dError> {
        match self.tok[i].parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.err(
                format!("field {i} ({what}) is `{}`", self.tok[i]),
                "a finite number",
            )),
        }
    }

    fn point(&self, i: usize, what: &str) -> Result<[f32; 3], Mp3dError> {
        Ok([
            self.float(i, what)?,
            self.float(i + 1, what)?,
            self.float(i + 2, what)?,
        ])
    }

    /// An optional back reference: -1 is none, otherwise an index below `len`.
    fn reference(
        &self,
        i: usize,
        what: &str,
        len: usize,
        section: &str,
    ) -> Result<Option<u32>, Mp3dError> {
        match self.int(i, what)? {
            -1 => Ok(None),
            v if v >= 0 && (v as usize) < len => Ok(Some(v as u32)),
            v => Err(self.err(
                format!("field {i} ({what}) is {v}"),
                format!("-1 or the index of one of the {len} `{section}` lines"),
            )),
        }
    }
}

const H_FORMAT: &str = "H name label #images #panoramas #vertices #surfaces #segments #objects #categories #regions #portals #levels ...";
const R_FORMAT: &str = "R region_index level_index 0 0 label px py pz ...";
const P_FORMAT: &str = "P name panorama_index region_index 0 px py pz ...";
const C_FORMAT: &str =
    "C category_index category_mapping_index category_mapping_name mpcat40_index mpcat40_name ...";
const O_FORMAT: &str = "O object_index region_index category_index px py pz ...";

/// Section counts of the `H` line, in the order of [`SECTIONS`].
const SECTIONS: [&str; 10] = [
    "L",
    "R",
    "portal P",
    "S",
    "V",
    "panorama P",
    "I",
    "C",
    "O",
    "E",
];

/// Parses a `.house` file. Errors name `file` and the line: a missing or malformed header, a
/// line with too few fields or a non-numeric field, a back reference to a
/// missing region/category, an unknown region label code, a section whose line count differs
/// from the header's (e.g. a truncated file).
pub fn parse_house_file(text: &str, file: &Path) -> Result<HouseFile, Mp3dError> {
    let mut out = HouseFile::default();
    // Header counts: levels, regions, portals, surfaces, vertices, panoramas, images, categories, objects, segments.
    let mut declared: Option<[usize; 10]> = None;
    let mut found = [0usize; 10];
    let mut p_lines = 0usize;
    let mut last_line = 0;
    for (no, raw) in text.lines().enumerate() {
        let no = no + 1;
        last_line = no;
        let tok: Vec<&str> = raw.split_whitespace().collect();
        if tok.is_empty() {
            continue;
        }
        let l = Line { file, no, tok };
        if l.tok[0] == "ASCII" {
            if declared.is_some() || l.tok.get(1) != Some(&"1.1") {
                return Err(l.err(format!("`{}`", raw.trim()), "`ASCII 1.1` as the first line"));
            }
            continue;
        }
        let Some(counts) = declared else {
            declared = Some(parse_header(&l, &mut out)?);
            continue;
        };
        let slot = section_of(&l, &mut p_lines, counts[2])?;
        let index = found[slot];
        found[slot] += 1;
        if found[slot] > counts[slot] {
            return Err(l.err(
                format!(
                    "more {} lines than the {} the header declares",
                    SECTIONS[slot], counts[slot]
                ),
                "the counts of the `H` line",
            ));
        }
        parse_entry(&l, slot, index, &counts, &mut out)?;
    }
    let Some(counts) = declared else {
        return Err(Mp3dError::HouseLine {
            file: file.to_path_buf(),
            line: last_line,
            problem: "no `H` header line".into(),
            expected: H_FORMAT.into(),
        });
    };
    check_counts(file, last_line, &counts, &found)?;
    Ok(out)
}

/// The `H` line (the first line after `ASCII 1.1`): sets the house name and returns the
/// section counts in the order of [`SECTIONS`].
fn parse_header(l: &Line, out: &mut HouseFile) -> Result<[usize; 10], Mp3dError> {
    if l.tok[0] != "H" {
        return Err(l.err(
            format!("`{}` line before the `H` header", l.tok[0]),
            H_FORMAT,
        ));
    }
    l.need(13, H_FORMAT)?;
    out.name = l.tok[1].to_string();
    let mut c = [0usize; 10];
    // H name label #images(3) #panoramas(4) #vertices(5) #surfaces(6) #segments(7)
    // #objects(8) #categories(9) #regions(10) #portals(11) #levels(12)
    for (slot, i) in [12, 10, 11, 6, 5, 4, 3, 9, 8, 7].into_iter().enumerate() {
        let v = l.int(i, "count")?;
        if v < 0 {
            return Err(l.err(format!("count field {i} is {v}"), "a count >= 0"));
        }
        c[slot] = v as usize;
    }
    Ok(c)
}

/// The section (index into [`SECTIONS`]) of a line after the header; `P` lines are portals
/// for the first `portals` of them, panoramas after.
fn section_of(l: &Line, p_lines: &mut usize, portals: usize) -> Result<usize, Mp3dError> {
    Ok(match l.tok[0] {
        "L" => 0,
        "R" => 1,
        "P" => {
            *p_lines += 1;
            if *p_lines <= portals { 2 } else { 5 }
        }
        "S" => 3,
        "V" => 4,
        "I" => 6,
        "C" => 7,
        "O" => 8,
        "E" => 9,
        "H" => return Err(l.err("a second `H` line", "one header per file")),
        other => {
            return Err(l.err(
                format!("unknown line type `{other}`"),
                "one of H L R P S V I C O E",
            ));
        }
    })
}

/// Interprets line `l`, entry `index` of section `slot`, into `out` (regions, panoramas,
/// categories and objects; the other sections are only counted).
fn parse_entry(
    l: &Line,
    slot: usize,
    index: usize,
    counts: &[usize; 10],
    out: &mut HouseFile,
) -> Result<(), Mp3dError> {
    match slot {
        1 => {
            l.need(9, R_FORMAT)?;
            let code = l.tok[5];
            let name = region_label_name(code).ok_or_else(|| Mp3dError::UnknownRegionCode {
                file: l.file.to_path_buf(),
                line: l.no,
                region: index,
                code: code.to_string(),
            })?;
            out.regions.push(Region {
                code: code.to_string(),
                name,
                pos: l.point(6, "px py pz")?,
            });
        }
        5 => {
            l.need(8, P_FORMAT)?;
            let region = l.reference(3, "region_index", counts[1], "R")?;
            out.panoramas.push(Panorama {
                name: l.tok[1].to_string(),
                region,
                pos: l.point(5, "px py pz")?,
            });
        }
        7 => {
            l.need(6, C_FORMAT)?;
            out.categories.push(Category {
                mapping_index: l.int(2, "category_mapping_index")?,
                name: l.tok[3].replace('#', " "),
                mpcat40_index: l.int(4, "mpcat40_index")?,
                mpcat40_name: l.tok[5].replace('#', " "),
            });
        }
        8 => {
            l.need(7, O_FORMAT)?;
            let region = l.reference(2, "region_index", counts[1], "R")?;
            let category = l.reference(3, "category_index", counts[7], "C")?;
            out.objects.push(HouseObject {
                region,
                category,
                pos: l.point(4, "px py pz")?,
            });
        }
        _ => {}
    }
    Ok(())
}

/// Every section has as many lines as the header declares (a short one: a truncated file).
fn check_counts(
    file: &Path,
    last_line: usize,
    counts: &[usize; 10],
    found: &[usize; 10],
) -> Result<(), Mp3dError> {
    for slot in 0..10 {
        if found[slot] != counts[slot] {
            return Err(Mp3dError::HouseLine {
                file: file.to_path_buf(),
                line: last_line,
                problem: format!("file ends after {} {} lines", found[slot], SECTIONS[slot]),
                expected: format!(
                    "{} as the `H` line declares (truncated file?)",
                    counts[slot]
                ),
            });
        }
    }
    Ok(())
}
