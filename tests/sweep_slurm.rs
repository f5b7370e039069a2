//! `powder sweep --slurm` on a real Slurm (issue 21): a single-node cluster on this machine
//! (Debian's slurm-wlm, started and stopped by scripts/slurm_cluster.sh), a 4-member sweep
//! submitted as a job array, waited for and collected; the collected table must equal the
//! local executor's. CI installs Slurm (scripts/setup.sh), so there this test must run: it
//! skips only where Slurm is not installed and CI is not set.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};


const SWEEP: &str = "base = \"base.toml\"\nbackend = \"cpu\"\n[vary]\n\"walls.friction\" = [0.0, 0.3]\n\"numerics.artificial_viscosity\" = [0.02, 0.05]\n[resources]\ncpus = 1\ntime = \"00:05:00\"\nthrottle = 2\n";

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// The cluster, stopped when the test ends (passed or not).
struct Cluster {
    dir: PathBuf,
    conf: String,
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        let o = Command::new("bash").arg(repo().join("scripts/slurm_cluster.sh")).arg("start").arg(dir).output().unwrap();
        assert!(o.status.success(), "the single-node cluster did not start: {}", text(&o));
        let line = String::from_utf8_lossy(&o.stdout).trim().to_string();
        let conf = line.strip_prefix("export SLURM_CONF=").unwrap_or_else(|| panic!("start printed {line:?}")).to_string();
        Cluster { dir: dir.to_path_buf(), conf }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new("bash").arg(repo().join("scripts/slurm_cluster.sh")).arg("stop").arg(&self.dir).output();
    }
}

fn powder(dir: &Path, args: &[&str], conf: Option<&str>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_powder"));
    c.args(args).current_dir(dir);
    if let Some(conf) = conf {
        c.env("SLURM_CONF", conf);
    }
    c.output().expect("powder runs")
}

#[test]
fn a_sweep_run_as_a_slurm_job_array_collects_to_the_local_executors_table() {
    let installed = Command::new("sh").args(["-c", "command -v slurmctld && command -v sbatch"]).output().is_ok_and(|o| o.status.success());
    if !installed {
        assert!(std::env::var_os("CI").is_none(), "CI must install Slurm (scripts/setup.sh runs scripts/slurm_cluster.sh install)");
        eprintln!("skipped: Slurm is not installed here (bash scripts/slurm_cluster.sh install, as root)");
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(repo().join("tests/data/tiny_dam_break_2d.toml")).unwrap();
    std::fs::write(d.path().join("base.toml"), base.replace("end_time = 0.5", "end_time = 0.1")).unwrap();
    std::fs::write(d.path().join("four.toml"), SWEEP).unwrap();

    let o = powder(d.path(), &["sweep", "four.toml", "-o", "local", "--local", "2", "--quiet"], None);
    assert!(o.status.success(), "{}", text(&o));
    let o = powder(d.path(), &["sweep", "collect", "local"], None);
    assert!(o.status.success(), "{}", text(&o));

    let cluster = Cluster::start(&d.path().join("cluster"));
    let started = std::time::Instant::now();
    let o = powder(d.path(), &["sweep", "four.toml", "-o", "slurm", "--slurm", "--wait"], Some(&cluster.conf));
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("Slurm job") && text(&o).contains("4 done"), "{}", text(&o));
    let waited = started.elapsed().as_secs_f64();
    let o = powder(d.path(), &["sweep", "collect", "slurm"], None);
    assert!(o.status.success(), "{}", text(&o));
    // Every member ran as an array task (Slurm wrote each task's output file) ...
    let tasks = std::fs::read_dir(d.path().join("slurm/slurm")).unwrap().count();
    assert_eq!(tasks, 4, "one Slurm output file per array task");
    // ... and the table is the local one, byte for byte (the CPU reference is deterministic
    // and the table holds no paths, hosts or times of day).
    let table = |dir: &str| std::fs::read_to_string(d.path().join(dir).join("collect/members.csv")).unwrap();
    assert_eq!(table("slurm"), table("local"));
    assert_eq!(table("slurm").lines().count(), 5);
    // A second submission finds nothing to do.
    let o = powder(d.path(), &["sweep", "four.toml", "-o", "slurm", "--slurm"], Some(&cluster.conf));
    assert!(o.status.success() && text(&o).contains("none needs work: 4 done"), "{}", text(&o));
    eprintln!("the Slurm array ran and was collected in {waited:.1} s");
}
