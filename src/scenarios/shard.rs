//! Sharding: shard I of N flies the flights whose index % N == I (0-based), a deterministic
//! slice that a Slurm job array or a Kubernetes Indexed Job fans out.
//!
//! `--shard` takes `I/N`; `auto` or `auto/N` (the index from the environment, the count from
//! the environment or N); `none` (the whole sweep whatever the environment says). Without
//! `--shard` the environment decides, and with none of these variables it is the whole sweep:
//!
//! | variable | meaning |
//! |---|---|
//! | `SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_MIN`, `SLURM_ARRAY_TASK_COUNT` | Slurm job array: I = ID - MIN, N = COUNT (`sbatch --array=0-N-1`; contiguous arrays only) |
//! | `JOB_COMPLETION_INDEX` | Kubernetes Indexed Job: I |
//! | `CCDRL_SHARDS` | the shard count N for an Indexed Job (set it to `completions`) |
use std::str::FromStr;

/// A shard that cannot be used: a count of 0, an index out of range, or sharding variables that
/// are missing, unparsable or inconsistent (the message names them).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ShardError(pub String);

/// One slice of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0-based.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// A checked shard: `index < count`.
    ///
    /// # Errors
    /// `count` 0 or `index >= count`.
    pub fn new(index: usize, count: usize) -> Result<Shard, ShardError> {
        if count == 0 {
            return Err(ShardError("shard count must be >= 1".into()));
        }
        if index >= count {
            return Err(ShardError(format!(
                "shard index {index} is out of range for {count} shards (0-based: 0..={})",
                count - 1
            )));
        }
        Ok(Shard { index, count })
    }

    /// The flights of this shard.
    pub fn keeps(&self, flight: usize) -> bool {
        flight % self.count == self.index
    }

    /// The JSON-lines file of this shard (shards never overwrite each other).
    pub fn file_name(&self) -> String {
        format!("flights.shard-{}-of-{}.jsonl", self.index, self.count)
    }

    /// Parses a shard file name back.
    pub fn from_file_name(name: &str) -> Option<Shard> {
        let rest = name.strip_prefix("flights.shard-")?.strip_suffix(".jsonl")?;
        let (i, n) = rest.split_once("-of-")?;
        Shard::new(i.parse().ok()?, n.parse().ok()?).ok()
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// What `--shard` asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShardArg {
    /// `I/N`.
    Fixed(Shard),
    /// `auto` (`None`) or `auto/N`.
    Auto(Option<usize>),
    /// `none`: the whole sweep.
    All,
}

impl FromStr for ShardArg {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let count = |n: &str| n.trim().parse::<usize>().map_err(|e| format!("shard count `{n}`: {e}"));
        match s.trim() {
            "none" => return Ok(ShardArg::All),
            "auto" => return Ok(ShardArg::Auto(None)),
            _ => {}
        }
        let Some((i, n)) = s.split_once('/') else {
            return Err(format!("`{s}`: expected I/N (0-based I < N), auto, auto/N or none"));
        };
        let n = count(n)?;
        if i.trim() == "auto" {
            Shard::new(0, n).map_err(|e| e.to_string())?;
            return Ok(ShardArg::Auto(Some(n)));
        }
        let i = i.trim().parse::<usize>().map_err(|e| format!("shard index `{i}`: {e}"))?;
        Shard::new(i, n).map(ShardArg::Fixed).map_err(|e| e.to_string())
    }
}

/// The shard to fly: from `arg`, else from the environment `env` (a variable's value by name).
/// Returns the shard and where it came from (for the log).
///
/// # Errors
/// `auto` without the variables, unparsable variables, an index out of range, or an Indexed
/// Job index without a count.
pub fn resolve(
    arg: Option<ShardArg>,
    env: impl Fn(&str) -> Option<String>,
) -> Result<Option<(Shard, String)>, ShardError> {
    let want = match arg {
        Some(ShardArg::Fixed(s)) => return Ok(Some((s, "--shard".into()))),
        Some(ShardArg::All) => return Ok(None),
        Some(ShardArg::Auto(n)) => Some(n),
        None => None,
    };
    let num = |name: &str| -> Result<Option<usize>, ShardError> {
        match env(name) {
            None => Ok(None),
            Some(v) => match v.trim().parse::<usize>() {
                Ok(x) => Ok(Some(x)),
                Err(e) => Err(ShardError(format!("environment variable {name}=`{v}`: {e}"))),
            },
        }
    };
    let cli_count = want.flatten();
    if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
        let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let Some(index) = id.checked_sub(min) else {
            return Err(ShardError(format!("SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}")));
        };
        let Some(count) = cli_count.or(num("SLURM_ARRAY_TASK_COUNT")?) else {
            return Err(ShardError(
                "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not: pass --shard auto/N".into(),
            ));
        };
        let s = Shard::new(index, count)?;
        return Ok(Some((s, format!("Slurm array task {id}"))));
    }
    if let Some(index) = num("JOB_COMPLETION_INDEX")? {
        let Some(count) = cli_count.or(num("CCDRL_SHARDS")?) else {
            return Err(ShardError(format!("JOB_COMPLETION_INDEX={index} is set but the shard count is not: set CCDRL_SHARDS or pass --shard auto/N")));
        };
        let s = Shard::new(index, count)?;
        return Ok(Some((s, format!("Indexed Job completion index {index}"))));
    }
    if want.is_some() {
        return Err(ShardError("--shard auto: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set".into()));
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
    }

    #[test]
    fn shard_arguments_parse_and_check_the_index() {
        assert_eq!("2/3".parse::<ShardArg>(), Ok(ShardArg::Fixed(Shard { index: 2, count: 3 })));
        assert!("3/3".parse::<ShardArg>().unwrap_err().contains("out of range"));
        assert!("0/0".parse::<ShardArg>().is_err());
        assert!("x/3".parse::<ShardArg>().is_err());
        assert_eq!("auto/4".parse::<ShardArg>(), Ok(ShardArg::Auto(Some(4))));
        assert_eq!("none".parse::<ShardArg>(), Ok(ShardArg::All));
    }

    #[test]
    fn the_environment_gives_the_shard_of_a_slurm_array_or_an_indexed_job() {
        let slurm = [("SLURM_ARRAY_TASK_ID", "5"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "8")];
        assert_eq!(resolve(None, env(&slurm)).unwrap().unwrap().0, Shard { index: 4, count: 8 });
        let k8s = [("JOB_COMPLETION_INDEX", "3"), ("CCDRL_SHARDS", "4")];
        assert_eq!(resolve(None, env(&k8s)).unwrap().unwrap().0, Shard { index: 3, count: 4 });
        let k8s_no_count = [("JOB_COMPLETION_INDEX", "3")];
        assert!(resolve(None, env(&k8s_no_count)).unwrap_err().to_string().contains("CCDRL_SHARDS"));
        let with_count = resolve(Some(ShardArg::Auto(Some(6))), env(&k8s_no_count)).unwrap().unwrap().0;
        assert_eq!(with_count, Shard { index: 3, count: 6 });
        assert!(resolve(None, env(&[("JOB_COMPLETION_INDEX", "4"), ("CCDRL_SHARDS", "4")])).is_err());
        assert_eq!(resolve(Some(ShardArg::All), env(&k8s)).unwrap(), None);
        assert_eq!(resolve(None, env(&[])).unwrap(), None);
        assert!(resolve(Some(ShardArg::Auto(None)), env(&[])).is_err());
        let fixed = Shard { index: 1, count: 2 };
        assert_eq!(resolve(Some(ShardArg::Fixed(fixed)), env(&k8s)).unwrap().unwrap().0, fixed);
        assert_eq!(Shard::from_file_name(&fixed.file_name()), Some(fixed));
    }
}
