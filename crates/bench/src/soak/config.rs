//! The monitor config a soak runs: the given (or shipped) one moved to the
//! run's private services, captures and command socket, and the trip rule
//! the soak scores read from it.

use super::plan::TripRule;
use super::SoakOptions;
use crate::error::bail;
use crate::{BenchError, Result};
use std::path::{Path, PathBuf};
use touchdown_monitor::{Arming, MonitorConfig};

/// The config the soak runs unless [`SoakOptions::config`] says otherwise.
const SHIPPED_CONFIG: &str = include_str!("../../../../configs/monitor.toml");

/// Writes the monitor config with this run's prefix and capture directory
/// to `dir`/monitor.toml; returns its path.
pub(super) fn write_config(opts: &SoakOptions, dir: &Path, prefix: &str) -> Result<PathBuf> {
    let (text, from) = match &opts.config {
        Some(p) => (
            std::fs::read_to_string(p).map_err(|source| BenchError::ConfigFile {
                from: p.display().to_string(),
                source,
            })?,
            p.display().to_string(),
        ),
        None => (SHIPPED_CONFIG.to_string(), "configs/monitor.toml".into()),
    };
    let mut table: toml::Table = match text.parse() {
        Ok(t) => t,
        Err(source) => return Err(BenchError::ConfigToml { from, source }),
    };
    let mut services = toml::Table::new();
    services.insert("prefix".into(), prefix.into());
    table.insert("services".into(), services.into());
    let capture = table
        .entry("capture")
        .or_insert_with(|| toml::Table::new().into());
    if let Some(c) = capture.as_table_mut() {
        c.insert(
            "dir".into(),
            dir.join("captures").display().to_string().into(),
        );
    }
    // Its own command socket beside the config, and (like `bench live`'s
    // monitor) allowed to run where the shared memory is not confined to a
    // rig: the soak runs on development machines too.
    let mut commands = toml::Table::new();
    commands.insert(
        "socket".into(),
        dir.join("monitor.sock").display().to_string().into(),
    );
    table.insert("commands".into(), commands.into());
    let runtime = table
        .entry("runtime")
        .or_insert_with(|| toml::Table::new().into());
    if let Some(r) = runtime.as_table_mut() {
        r.insert("unconfined".into(), "warn".into());
    }
    let path = dir.join("monitor.toml");
    std::fs::write(
        &path,
        format!(
            "# {from}, services, captures and the command socket moved for `touchdown bench soak`\n{}",
            toml::to_string(&table)?
        ),
    )?;
    Ok(path)
}

/// The rule the soak scores, from the monitor's config; refuses configs
/// whose trips it cannot predict.
pub(super) fn trip_rule(cfg: &MonitorConfig) -> Result<TripRule> {
    if cfg.vvala.is_some() {
        bail!(
            "the soak predicts sliding-Vval trips only; remove [setpoints.vvala] from the config"
        );
    }
    if cfg.inhibit {
        bail!("alarm.inhibit = true: the monitor would never raise relevitate");
    }
    let arm_on_drop = match cfg.arming {
        Arming::Always => false,
        Arming::AmbOff => true,
        Arming::Command => bail!(
            "alarm.arming = \"command\": the soak does not arm the monitor; use \"always\" or \"amb-off\""
        ),
    };
    Ok(TripRule {
        window: cfg.window,
        danger_per_s: cfg.vval.danger_per_s,
        delay_samples: cfg.vval.delay_samples,
        votes: cfg.votes,
        arm_on_drop,
    })
}
