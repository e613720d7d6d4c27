//! The CLI's integration tests, one test binary whose modules are the files beside this one
//! (`cargo test -p terrawatt-cli --test cli plan::` runs one file's): one link instead of one per
//! file, and the helpers in `common` and `mutation` compiled once.

mod common;
mod mutation;

mod borealtc;
mod estimate;
mod field;
mod fuzz_cli;
mod fuzz_readers;
mod measure;
mod numpy_files;
mod plan;
mod real_files;
mod robustness;
mod simulate;
mod study;
mod walkthrough;
