//! The memory the process may still take, by the limits other than the machine's: its
//! address-space limit (`RLIMIT_AS`, as `ulimit -v` sets it) less what it already maps, and
//! the memory limit of its control group (cgroup v2 `memory.max`, v1
//! `memory.limit_in_bytes`) less what the group already uses, for the group and each of its
//! ancestors. On Linux these are read from `/proc` and `/sys/fs/cgroup`; elsewhere, or where a
//! file cannot be read, that limit is unknown (`None`), as is a limit that is not set.
//!
//! The `parse_*` functions take a file's text, so that they can be checked on samples.

use std::path::{Path, PathBuf};

/// Where cgroup v2 (unified) hierarchies are mounted, and cgroup v1 memory hierarchies.
const CGROUP_V2_MOUNT: &str = "/sys/fs/cgroup";
const CGROUP_V1_MEMORY_MOUNT: &str = "/sys/fs/cgroup/memory";

/// Bytes the address space may still grow by: the soft `RLIMIT_AS` of `/proc/self/limits`
/// less `VmSize` of `/proc/self/status`; `None` when there is no such limit or it cannot be
/// read.
pub fn address_space_headroom() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let limit = parse_address_space_limit(&limits)?;
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let mapped = parse_status_bytes(&status, "VmSize")?;
    Some(limit.saturating_sub(mapped))
}

/// Bytes the process's control groups may still grow by: the smallest limit less usage over
/// its cgroup v2 group and v1 memory group and their ancestors (`/proc/self/cgroup`); `None`
/// when none of them sets a limit or they cannot be read.
pub fn cgroup_headroom() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let (v2, v1) = parse_cgroup_paths(&text);
    let v2 = v2.and_then(|p| {
        headroom_up_from(Path::new(CGROUP_V2_MOUNT), p, "memory.max", "memory.current")
    });
    let v1 = v1.and_then(|p| {
        headroom_up_from(
            Path::new(CGROUP_V1_MEMORY_MOUNT),
            p,
            "memory.limit_in_bytes",
            "memory.usage_in_bytes",
        )
    });
    [v2, v1].into_iter().flatten().min()
}

/// The smallest headroom ([`parse_cgroup_headroom`]) of the group at `path` under `mount` and
/// of its ancestors up to `mount` itself.
fn headroom_up_from(mount: &Path, path: &str, limit: &str, usage: &str) -> Option<u64> {
    let mut dirs: Vec<PathBuf> = Vec::new();
    let mut dir = mount.join(path.trim_start_matches('/'));
    loop {
        dirs.push(dir.clone());
        if dir == mount || !dir.pop() || !dir.starts_with(mount) {
            break;
        }
    }
    dirs.iter()
        .filter_map(|d| {
            let limit = std::fs::read_to_string(d.join(limit)).ok()?;
            let usage = std::fs::read_to_string(d.join(usage)).ok()?;
            parse_cgroup_headroom(&limit, &usage)
        })
        .min()
}

/// The soft limit of the `Max address space` row of a `/proc/self/limits` text, in bytes;
/// `None` for `unlimited` or a text without the row.
pub fn parse_address_space_limit(limits: &str) -> Option<u64> {
    let row = limits.lines().find_map(|l| l.strip_prefix("Max address space"))?;
    row.split_whitespace().next()?.parse().ok()
}

/// A `Key:  N kB` field of a `/proc/self/status` text (`VmSize`, `VmRSS`, ...), in bytes.
pub fn parse_status_bytes(status: &str, key: &str) -> Option<u64> {
    let row = status.lines().find_map(|l| l.strip_prefix(key)?.strip_prefix(':'))?;
    let mut fields = row.split_whitespace();
    let kib: u64 = fields.next()?.parse().ok()?;
    match fields.next() {
        Some("kB") => kib.checked_mul(1024),
        _ => None,
    }
}

/// The process's cgroup paths in a `/proc/self/cgroup` text: the v2 (unified, `0::PATH`)
/// group and the v1 group of the memory controller (`N:memory,...:PATH`).
pub fn parse_cgroup_paths(text: &str) -> (Option<&str>, Option<&str>) {
    let (mut v2, mut v1) = (None, None);
    for line in text.lines() {
        let mut fields = line.splitn(3, ':');
        let (Some(id), Some(controllers), Some(path)) =
            (fields.next(), fields.next(), fields.next())
        else {
            continue;
        };
        if id == "0" && controllers.is_empty() {
            v2 = Some(path);
        } else if controllers.split(',').any(|c| c == "memory") {
            v1 = Some(path);
        }
    }
    (v2, v1)
}

/// What a group may still take: its limit file's value (`max`, no limit, is `None`) less its
/// usage file's, in bytes (0 when usage has reached the limit); `None` without a limit or for
/// a text that is not a byte count.
pub fn parse_cgroup_headroom(limit: &str, usage: &str) -> Option<u64> {
    let limit = limit.trim();
    if limit == "max" {
        return None;
    }
    let limit: u64 = limit.parse().ok()?;
    let usage: u64 = usage.trim().parse().ok()?;
    Some(limit.saturating_sub(usage))
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: &str = "\
Limit                     Soft Limit           Hard Limit           Units     
Max cpu time              unlimited            unlimited            seconds   
Max stack size            8388608              unlimited            bytes     
Max address space         6144000000           unlimited            bytes     
Max file locks            unlimited            unlimited            locks     
";

    #[test]
    fn the_address_space_limit_is_the_soft_limit_of_its_row() {
        assert_eq!(parse_address_space_limit(LIMITS), Some(6_144_000_000));
        let unlimited = LIMITS.replace("6144000000 ", "unlimited  ");
        assert_eq!(parse_address_space_limit(&unlimited), None);
        assert_eq!(parse_address_space_limit("Limit  Soft Limit\n"), None);
    }

    #[test]
    fn status_fields_are_read_in_kib() {
        let status = "Name:\tdexmorph\nVmPeak:\t  20000 kB\nVmSize:\t   3892 kB\nVmRSS:\t 12 kB\n";
        assert_eq!(parse_status_bytes(status, "VmSize"), Some(3892 * 1024));
        assert_eq!(parse_status_bytes(status, "VmRSS"), Some(12 * 1024));
        assert_eq!(parse_status_bytes(status, "VmSwap"), None);
        assert_eq!(parse_status_bytes("VmSize:\t12 pages\n", "VmSize"), None);
    }

    #[test]
    fn cgroup_paths_of_v2_v1_and_hybrid_systems() {
        assert_eq!(
            parse_cgroup_paths("0::/user.slice/app-2.scope\n"),
            (Some("/user.slice/app-2.scope"), None)
        );
        let v1 = "12:pids:/docker/ab\n4:memory:/docker/ab\n1:name=systemd:/docker/ab\n";
        assert_eq!(parse_cgroup_paths(v1), (None, Some("/docker/ab")));
        let hybrid = "5:cpu,memory:/jobs/7\n1:cpu:/\n0::/\n";
        assert_eq!(parse_cgroup_paths(hybrid), (Some("/"), Some("/jobs/7")));
        assert_eq!(parse_cgroup_paths("garbage\n"), (None, None));
    }

    #[test]
    fn cgroup_headroom_is_limit_less_usage_and_max_is_no_limit() {
        // cgroup v2
        assert_eq!(parse_cgroup_headroom("max\n", "123456\n"), None);
        assert_eq!(parse_cgroup_headroom("1073741824\n", "73741824\n"), Some(1_000_000_000));
        assert_eq!(parse_cgroup_headroom("1000\n", "4000\n"), Some(0));
        // cgroup v1: no limit is a very large number, which never wins the minimum.
        assert_eq!(
            parse_cgroup_headroom("9223372036854771712\n", "764436480\n"),
            Some(9_223_372_036_854_771_712 - 764_436_480)
        );
        assert_eq!(parse_cgroup_headroom("", "0"), None);
        assert_eq!(parse_cgroup_headroom("12", "x"), None);
    }

    #[test]
    fn cgroup_limits_are_read_up_to_the_mount() {
        let root = std::env::temp_dir().join(format!("cgroup-test-{}", std::process::id()));
        let group = root.join("jobs/7");
        std::fs::create_dir_all(&group).unwrap();
        let write = |dir: &Path, limit: &str, usage: &str| {
            std::fs::write(dir.join("memory.max"), limit).unwrap();
            std::fs::write(dir.join("memory.current"), usage).unwrap();
        };
        write(&group, "max\n", "100\n");
        write(&root.join("jobs"), "5000\n", "1000\n");
        write(&root, "9000\n", "500\n");
        let headroom = |p| headroom_up_from(&root, p, "memory.max", "memory.current");
        assert_eq!(headroom("/jobs/7"), Some(4000));
        write(&root, "3000\n", "500\n");
        assert_eq!(headroom("/jobs/7"), Some(2500));
        assert_eq!(headroom("/"), Some(2500));
        assert_eq!(headroom("/elsewhere"), Some(2500));
        std::fs::remove_dir_all(&root).unwrap();
        assert_eq!(headroom("/jobs/7"), None);
    }
}
