//! The one config loader: read a TOML file, deserialize it, resolve its relative paths against
//! the file's folder, validate it. Every config of the workspace (vehicle profiles, missions,
//! scenarios, `service.toml`, `ppo.toml`, training plans, sweeps) loads through [`load`] or
//! [`load_with`]; the errors are [`ConfigError`]s that name the file (and the key, when one
//! is at fault), and the library error types wrap them.
use crate::error::ConfigError;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// A TOML config type: how its values are checked and which of its paths are file-relative.
pub trait ConfigFile: DeserializeOwned {
    /// What the check needs besides the file (e.g. the vehicle a mission is checked against);
    /// `()` for a self-contained file.
    type Context: ?Sized;

    /// Checks every value; `file` labels the error.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming the first bad key.
    fn validate(&self, file: &Path, cx: &Self::Context) -> Result<(), ConfigError>;

    /// Makes every relative path the file holds relative to `dir`, the file's folder (called by
    /// [`load_with`] after [`ConfigFile::validate`]). The default holds no path.
    fn resolve_paths(&mut self, _dir: &Path) {}
}

/// Reads, parses, validates and resolves a self-contained config file.
///
/// # Errors
/// As [`load_with`].
pub fn load<T: ConfigFile<Context = ()>>(file: &Path) -> Result<T, ConfigError> {
    load_with(file, &())
}

/// Reads `file`, parses it into `T`, validates it against `cx`, then resolves its relative paths
/// against the file's folder.
///
/// # Errors
/// [`ConfigError::Io`] (the file cannot be read), [`ConfigError::Parse`] (bad TOML, an unknown
/// or mistyped key: the message names it) or [`ConfigError::Invalid`] (a value out of range).
pub fn load_with<T: ConfigFile>(file: &Path, cx: &T::Context) -> Result<T, ConfigError> {
    let mut t: T = parse_with(&read_text(file)?, file, cx)?;
    t.resolve_paths(folder(file));
    Ok(t)
}

/// Parses and validates TOML text; `file` labels errors. Paths stay as written.
///
/// # Errors
/// [`ConfigError::Parse`] or [`ConfigError::Invalid`].
pub fn parse_with<T: ConfigFile>(text: &str, file: &Path, cx: &T::Context) -> Result<T, ConfigError> {
    let t: T = from_toml(text, file)?;
    t.validate(file, cx)?;
    Ok(t)
}

/// The file's text.
///
/// # Errors
/// [`ConfigError::Io`] naming the file.
pub fn read_text(file: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(file).map_err(|source| ConfigError::Io { file: file.to_path_buf(), source })
}

/// TOML text parsed into `T`, unchecked.
///
/// # Errors
/// [`ConfigError::Parse`] naming the file; the parser's message names the key and line.
pub fn from_toml<T: DeserializeOwned>(text: &str, file: &Path) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Parse { file: file.to_path_buf(), message: e.to_string() })
}

/// The folder relative paths in `file` are relative to (`.` for a bare file name).
pub fn folder(file: &Path) -> &Path {
    file.parent().unwrap_or(Path::new("."))
}

/// `p` made relative to `dir` if it is relative (an absolute path stays as it is).
pub fn resolve(dir: &Path, p: &mut PathBuf) {
    if p.is_relative() {
        *p = dir.join(&*p);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    /// A config with one number and one path, for the loader's own checks.
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Demo {
        gain: f64,
        data: PathBuf,
    }

    impl ConfigFile for Demo {
        type Context = ();
        fn validate(&self, file: &Path, _: &()) -> Result<(), ConfigError> {
            crate::error::check_positive(file, "gain", self.gain)
        }
        fn resolve_paths(&mut self, dir: &Path) {
            resolve(dir, &mut self.data);
        }
    }

    fn write(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("ccdrl-config-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join(name);
        std::fs::write(&f, text).unwrap();
        f
    }

    // The four tests below were seen to fail (in one run, with these four breaks applied at once,
    // each test reaching only its own): `resolve_paths` not called in `load_with`, `read_text`
    // mapping its error to `Parse`, `from_toml` replacing the parser's message by "bad TOML",
    // and `validate` not called in `parse_with`.

    #[test]
    fn a_relative_path_is_relative_to_the_file_and_an_absolute_one_stays() {
        let f = write("ok.toml", "gain = 2.0\ndata = \"sub/d.bin\"\n");
        let d: Demo = load(&f).unwrap();
        assert_eq!(d.data, f.parent().unwrap().join("sub/d.bin"));
        let f = write("abs.toml", "gain = 2.0\ndata = \"/abs/d.bin\"\n");
        assert_eq!(load::<Demo>(&f).unwrap().data, PathBuf::from("/abs/d.bin"));
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_the_path() {
        let f = std::env::temp_dir().join("ccdrl-config-file-no-such-file.toml");
        let e = load::<Demo>(&f).unwrap_err();
        assert!(matches!(e, ConfigError::Io { .. }), "{e:?}");
        let s = e.to_string();
        assert!(s.contains("no-such-file.toml") && s.contains("cannot read"), "{s}");
    }

    #[test]
    fn an_unknown_or_mistyped_key_is_a_parse_error_naming_the_path_and_the_key() {
        let f = write("unknown.toml", "gain = 2.0\ndata = \"d\"\ngian = 1.0\n");
        let e = load::<Demo>(&f).unwrap_err();
        assert!(matches!(e, ConfigError::Parse { .. }), "{e:?}");
        let s = e.to_string();
        assert!(s.contains("unknown.toml") && s.contains("gian"), "{s}");
        let f = write("typed.toml", "gain = \"high\"\ndata = \"d\"\n");
        let s = load::<Demo>(&f).unwrap_err().to_string();
        assert!(s.contains("typed.toml") && s.contains("gain"), "{s}");
    }

    #[test]
    fn a_value_out_of_range_is_an_invalid_error_naming_the_path_and_the_key() {
        let f = write("range.toml", "gain = -1.0\ndata = \"d\"\n");
        let e = load::<Demo>(&f).unwrap_err();
        assert!(matches!(&e, ConfigError::Invalid { key, .. } if key == "gain"), "{e:?}");
        assert!(e.to_string().contains("range.toml"), "{e}");
    }
}
