//! `morphwing serve`: the SITL vehicle's arguments, link and signing options.

use crate::*;

#[derive(Args)]
pub(crate) struct ServeArgs {
    #[command(flatten)]
    pub(crate) aircraft: AircraftArg,
    /// MAVLink system id of the first vehicle.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=255))]
    pub(crate) sysid: u8,
    /// Number of vehicles in this process (system ids sysid, sysid+1, …;
    /// ports offset by 1 per vehicle).
    #[arg(long, default_value_t = 1)]
    pub(crate) vehicles: usize,
    /// Instance number of the first vehicle: offsets every local port and
    /// the API remote port (as PX4's `-i`).
    #[arg(short = 'i', long, default_value_t = 0)]
    pub(crate) instance: u16,
    /// Ground-station remote (HOST:PORT, not offset by the instance).
    #[arg(long, default_value = "127.0.0.1:14550", value_name = "HOST:PORT")]
    pub(crate) gcs: String,
    /// API remote (HOST:PORT, offset by the instance).
    #[arg(long, default_value = "127.0.0.1:14540", value_name = "HOST:PORT")]
    pub(crate) api: String,
    /// Extra link: LOCAL_PORT (serve whoever sends to it) or
    /// LOCAL_PORT:HOST:REMOTE_PORT (LOCAL_PORT 0: any free port); repeatable.
    #[arg(long = "link", value_name = "SPEC")]
    pub(crate) links: Vec<String>,
    /// No default links (only --link ones).
    #[arg(long)]
    pub(crate) no_default_links: bool,
    /// Local address to bind.
    #[arg(long, default_value = "0.0.0.0")]
    pub(crate) bind: String,
    /// The initial trim (HOLD's α; HOLD returns β and roll to zero).
    #[command(flatten)]
    pub(crate) target: TargetArgs,
    #[command(flatten)]
    pub(crate) morph: MorphArgs,
    /// Speed-up factor (heartbeats stay at 1 Hz wall clock; the offboard
    /// timeout stays the same in wall-clock time).
    #[arg(long, default_value_t = 1.0)]
    pub(crate) speedup: f64,
    /// Lockstep: the simulation advances only on MAV_CMD_MORPHWING_STEP
    /// (44000), so runs are bit-for-bit reproducible.
    #[arg(long)]
    pub(crate) lockstep: bool,
    /// Record every frame, both directions, to this .tlog.
    #[arg(long, value_name = "FILE")]
    pub(crate) tlog: Option<PathBuf>,
    /// MAVLink 2 signing: 32-byte key file (raw bytes, or 64 hex digits).
    #[arg(long, value_name = "FILE", conflicts_with = "signing_passphrase")]
    pub(crate) signing_key: Option<PathBuf>,
    /// MAVLink 2 signing: key = SHA-256 of this passphrase (as MAVProxy's
    /// `signing setup`).
    #[arg(long, value_name = "TEXT")]
    pub(crate) signing_passphrase: Option<String>,
    /// Stop after this many wall-clock seconds.
    #[arg(long, value_name = "S")]
    pub(crate) duration: Option<f64>,
    /// Stop when process PID exits (Linux; what `mission run --via spawn`
    /// passes its vehicle: its own id).
    #[arg(long, value_name = "PID")]
    pub(crate) exit_with: Option<u32>,
    /// Write per-vehicle statistics (frames, drops by reason, lag) as JSON on exit.
    #[arg(long, value_name = "FILE")]
    pub(crate) stats_json: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub(crate) quiet: bool,
}

pub(crate) fn host_port(flag: &str, s: &str) -> Result<(String, u16)> {
    let (h, p) = s
        .rsplit_once(':')
        .with_context(|| format!("{flag} {s:?}: expected HOST:PORT"))?;
    let p = p
        .parse::<u16>()
        .with_context(|| format!("{flag} {s:?}: bad port {p:?}"))?;
    Ok((h.to_string(), p))
}

pub(crate) fn signing_key(a: &ServeArgs) -> Result<Option<[u8; 32]>> {
    use morphwing::sitl::wire::Signing;
    if let Some(p) = &a.signing_passphrase {
        if p.is_empty() {
            bail!("--signing-passphrase: empty passphrase");
        }
        return Ok(Some(Signing::key_from_passphrase(p)));
    }
    let Some(path) = &a.signing_key else {
        return Ok(None);
    };
    let bytes = std::fs::read(path).with_context(|| format!("--signing-key {}", path.display()))?;
    if bytes.len() == 32 {
        let mut k = [0u8; 32];
        k.copy_from_slice(&bytes);
        return Ok(Some(k));
    }
    let text = String::from_utf8_lossy(&bytes);
    let hex = text.trim();
    if hex.len() == 64 && hex.chars().all(|c| c.is_ascii_hexdigit()) {
        let mut k = [0u8; 32];
        for (i, b) in k.iter_mut().enumerate() {
            *b = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16)
                .with_context(|| format!("--signing-key {}: bad hex", path.display()))?;
        }
        return Ok(Some(k));
    }
    bail!(
        "--signing-key {}: expected 32 raw bytes or 64 hex digits, found {} bytes",
        path.display(),
        bytes.len()
    )
}

pub(crate) fn run_serve(a: ServeArgs) -> Result<i32> {
    use morphwing::sitl::server::{serve, LinkSpec, ServeConfig};
    use morphwing::sitl::vehicle::VehicleConfig;
    if !(a.speedup.is_finite() && a.speedup > 0.0 && a.speedup <= 10_000.0) {
        bail!("--speedup {}: must be in (0, 10000]", a.speedup);
    }
    if a.vehicles == 0 || a.vehicles > 250 {
        bail!("--vehicles {}: must be in 1..=250", a.vehicles);
    }
    if let Some(d) = a.duration {
        if !(d.is_finite() && d > 0.0) {
            bail!("--duration {d}: must be a positive number of seconds");
        }
    }
    let initial = a.target.target();
    initial
        .validate()
        .context("initial flight condition (--speed, --alpha, --beta, --roll)")?;
    let mut links = if a.no_default_links {
        vec![]
    } else {
        ServeConfig::default_links(host_port("--gcs", &a.gcs)?, host_port("--api", &a.api)?)
    };
    for l in &a.links {
        links.push(LinkSpec::parse(l).map_err(anyhow::Error::msg)?);
    }
    if links.is_empty() {
        bail!("no links: drop --no-default-links or add --link");
    }
    let aircraft = a.aircraft.load()?;
    let morph = a.morph.config(&aircraft)?;
    let cfg = ServeConfig {
        aircraft,
        vehicle: VehicleConfig {
            system_id: a.sysid,
            initial,
            morph,
            speedup: a.speedup,
            lockstep: a.lockstep,
        },
        vehicles: a.vehicles,
        instance: a.instance,
        bind: a.bind.clone(),
        links,
        tlog: a.tlog.clone(),
        signing_key: signing_key(&a)?,
        duration: a.duration.map(std::time::Duration::from_secs_f64),
        exit_with: a.exit_with,
        stats_json: a.stats_json.clone(),
        verbose: !a.quiet,
        banner: None,
    };
    if let Some(p) = a.tlog.as_ref().and_then(|p| p.parent()) {
        if !p.as_os_str().is_empty() {
            std::fs::create_dir_all(p).with_context(|| format!("creating {}", p.display()))?;
        }
    }
    let mut cfg = cfg;
    // Printed by serve once every socket is bound (a bind error comes
    // alone, before it).
    cfg.banner = Some(format!(
        "morphwing serve: {} vehicle(s), trimmed at U = {} m/s, alpha = {} rad{}; {}{}{}",
        a.vehicles,
        a.target.speed,
        a.target.alpha,
        match (a.target.beta, a.target.roll) {
            (0.0, 0.0) => " (level)".to_string(),
            (b, r) => format!(", beta = {b} rad, roll = {r} rad"),
        },
        if a.lockstep {
            "lockstep (MAV_CMD_MORPHWING_STEP advances time)".to_string()
        } else {
            format!("speed-up {}x", a.speedup)
        },
        if cfg.signing_key.is_some() {
            ", signing on"
        } else {
            ""
        },
        match &a.tlog {
            Some(p) => format!(", tlog {}", p.display()),
            None => String::new(),
        }
    ));
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the tokio runtime")?;
    // serve prints each vehicle's links and connection strings once every
    // socket is bound (a bind error comes first, alone).
    let reports = rt.block_on(serve(cfg));
    let reports = reports.map_err(anyhow::Error::msg)?;
    if !a.quiet {
        for r in &reports {
            let drops: u64 = r.dropped.values().sum();
            println!(
                "vehicle {}: {:.1} s simulated in {:.1} s ({:.1}x), {} frames sent, {} received, {} dropped, {} setpoints ({} refused), {} failsafes, {} restarts after departures, {} commanded resets, {} landings, {} crashes",
                r.system_id, r.sim_time, r.wall_time, r.speedup, r.frames_sent, r.frames_received,
                drops + r.flood_dropped + r.kernel_dropped, r.setpoints, r.rejected_setpoints, r.failsafes, r.resets, r.commanded_resets, r.landings, r.crashes
            );
        }
    }
    Ok(0)
}
