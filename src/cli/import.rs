//! `tasguard import`: a TAS-Paths `.taspaths` file as a tasguard TOML instrument file.

use std::path::PathBuf;

use clap::Args;

use super::output::Failure;
use crate::instrument_file::{read_params, ConfigError};
use crate::model::Instrument;

#[derive(Args, Debug)]
pub struct ImportArgs {
    pub file: PathBuf,
}

pub fn run_import(a: ImportArgs) -> Result<i32, Failure> {
    let file = a.file;
    let (params, _) = read_params(&file)?;
    Instrument::from_params(params.clone()).map_err(|e| ConfigError {
        file: file.display().to_string(),
        line: None,
        key: Some(e.path.to_string()),
        message: e.message,
    })?;
    print!("{}", crate::import::to_toml(&params));
    Ok(0)
}
