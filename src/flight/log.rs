//! The per-step flight log's CSV form (the row itself is the autopilot's [`LogRow`]).
use std::io::Write;
use std::path::Path;

pub use crate::autopilot::LogRow;

/// The CSV header matching [`LogRow`].
pub const CSV_HEADER: &str = "t,x,y,z,vx,vy,vz,roll,pitch,yaw,p,q,r,x_ref,y_ref,z_ref,vx_ref,vy_ref,vz_ref,n1,n2,n3,n4,l1,l2,l3,l4,l1_sp,l2_sp,l3_sp,l4_sp,reward,state_age_ms,clock_offset_ms";

/// Writes `rows` to `path` as CSV with a header row.
pub fn write_csv(path: &Path, rows: &[LogRow]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "{CSV_HEADER}")?;
    for r in rows {
        writeln!(w, "{}", csv_line(r))?;
    }
    w.flush()
}

/// One CSV row of `r` (the columns of [`CSV_HEADER`]), as [`write_csv`] and the flight logs write it.
pub fn csv_line(r: &LogRow) -> String {
    let mut line = format!("{:.3}", r.t);
    for v in
        r.p.iter()
            .chain(&r.v)
            .chain(&r.euler)
            .chain(&r.w)
            .chain(&r.p_ref)
            .chain(&r.v_ref)
            .chain(&r.rotors)
            .chain(&r.arms)
            .chain(&r.arm_sp)
    {
        line.push_str(&format!(",{v:.9}"));
    }
    line.push_str(&format!(",{:.9},{:.3},{:.3}", r.reward, r.state_age * 1e3, r.clock_offset * 1e3));
    line
}

/// A file-name form of a controller name: `single:1` -> `single1`,
/// `ccdrl@config/policies/robust` -> `ccdrlconfigpoliciesrobust` (no separators).
pub fn file_stem(name: &str) -> String {
    name.chars().filter(|c| c.is_ascii_alphanumeric() || "-_.".contains(*c)).collect()
}
