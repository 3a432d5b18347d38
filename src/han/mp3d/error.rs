//! Errors of the Matterport3D readers. Every variant names the file it comes from and, where it
//! applies, the scan, viewpoint, field or line, and says what was expected.

use std::path::PathBuf;

use crate::han::house::HouseError;

/// Why a Matterport3D file could not be turned into a house.
#[derive(Debug, thiserror::Error)]
pub enum Mp3dError {
    #[error("{}: cannot read: {source}", file.display())]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: malformed JSON ({source}); expected {expected}", file.display())]
    Json {
        file: PathBuf,
        #[source]
        source: serde_json::Error,
        expected: &'static str,
    },
    #[error("{}: scan {scan}, viewpoint #{index} ({id}): field `{field}` {problem}; expected {expected}", file.display())]
    Field {
        file: PathBuf,
        scan: String,
        index: usize,
        id: String,
        field: &'static str,
        problem: String,
        expected: String,
    },
    #[error("{}: scan {scan}: viewpoint {id} is listed twice (entries #{first} and #{second}); expected unique image ids", file.display())]
    DuplicateViewpoint {
        file: PathBuf,
        scan: String,
        id: String,
        first: usize,
        second: usize,
    },
    #[error("{}: scan {scan}: no viewpoint has `included: true`; expected at least one", file.display())]
    NoViewpoints { file: PathBuf, scan: String },
    #[error(
        "{}: scan {scan}: viewpoint {viewpoint} is not in the connectivity graph {}; expected only ids of that graph",
        file.display(),
        graph.display()
    )]
    UnknownViewpoint {
        file: PathBuf,
        scan: String,
        viewpoint: String,
        graph: PathBuf,
    },
    #[error("{}: scan {scan}, viewpoint {viewpoint}, object {object}: field `{field}` {problem}; expected {expected}", file.display())]
    Sighting {
        file: PathBuf,
        scan: String,
        viewpoint: String,
        object: String,
        field: &'static str,
        problem: String,
        expected: String,
    },
    #[error("{}:{line}: {problem}; expected {expected}", file.display())]
    HouseLine {
        file: PathBuf,
        line: usize,
        problem: String,
        expected: String,
    },
    #[error(
        "{}:{line}: region {region} has unknown label code `{code}`; expected one of {}",
        file.display(),
        super::REGION_LABELS.iter().map(|(c, _)| *c).collect::<Vec<_>>().join(" ")
    )]
    UnknownRegionCode {
        file: PathBuf,
        line: usize,
        region: usize,
        code: String,
    },
    #[error("{}: scan {scan}: viewpoint {viewpoint} has no `P` panorama line in {}; expected one per included viewpoint", file.display(), house_file.display())]
    MissingPanorama {
        file: PathBuf,
        scan: String,
        viewpoint: String,
        house_file: PathBuf,
    },
    #[error("{}: no scans found; expected files named <scan>_connectivity.json", dir.display())]
    NoScans { dir: PathBuf },
    #[error("scan {scan} (from {}): invalid house: {source}", file.display())]
    House {
        file: PathBuf,
        scan: String,
        #[source]
        source: HouseError,
    },
}
