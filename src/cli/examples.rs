//! The examples of each `--help`.

/// The examples of each `--help` and `-h` (`after_help`): one command a
/// line, each runnable as written from the repository root (a test,
/// `tests/help_examples.rs`, runs every one).
pub(crate) const EX_TOP: &str = "\
Examples:
  morphwing serve                                   # the SITL vehicle: API scripts on 14540, a GCS on 14550
  morphwing mission run mission_specs/paper         # the paper's 20 maneuvers, headless
  morphwing trim --speed 25 --alpha 0.2             # one trim point
Every command's --help (or -h) has its own examples.";
pub(crate) const EX_AIRCRAFT: &str = "\
Examples:
  morphwing aircraft show                           # TOML + mass properties, neutral point
  morphwing aircraft show --write my_uav.toml       # edit it, then --aircraft my_uav.toml anywhere";
pub(crate) const EX_AIRCRAFT_SHOW: &str = "\
Examples:
  morphwing aircraft show
  morphwing aircraft show --write my_uav.toml       # to edit and pass back with --aircraft
  morphwing aircraft show --aircraft my_uav.toml --speed 40
  morphwing aircraft show --sections out/sections  # fused elevator section vs XFOIL and thin-airfoil flap (CSV, SVG)";
pub(crate) const EX_SIM: &str = "\
Examples:
  morphwing sim --duration 60                       # trimmed level flight at 25 m/s
  morphwing sim --duration 60 --thrust 0            # the same trim, then a glide
  morphwing sim --schedule scripts/example_schedule.toml --duration 30 --out out/run1   # scheduled morphing";
pub(crate) const EX_TRIM: &str = "\
Examples:
  morphwing trim --speed 25 --alpha 0.2
  morphwing trim --speed 25 --alpha 0.2 --beta 0.2 --gamma 0.3 --constraint inboard --json
  morphwing trim --alpha 0.05 --roll 0.5236         # a coordinated turn at 30° of bank";
pub(crate) const EX_TRIM_SPACE: &str = "\
Examples:
  morphwing trim-space --gamma 0.3 --constraint inboard
  morphwing trim-space --morph sweep --n-alpha 100 --n-beta 100 --json
  morphwing trim-space --speeds 25,30,40,50         # airspeed sweep of the extents
  morphwing trim-space --hold 60 --out out/hold     # the holding map (closed loop)
  morphwing trim-space --roll 0.5236 --hold 60      # … of coordinated turns at 30° of bank";
pub(crate) const EX_TURBULENCE: &str = "\
Examples:
  morphwing turbulence                              # 1 h, moderate, 25 m/s, 100 m
  morphwing turbulence --level light --height 300 --seed 7
  morphwing turbulence --level 2.5 --duration 600 --out out/turb   # σ_w = 2.5 m/s";
pub(crate) const EX_STABILITY: &str = "\
Examples:
  morphwing stability --speed 25 --alpha 0
  morphwing stability --alpha -0.2 --beta 0.1 --gamma 0.3 --constraint inboard --json";
pub(crate) const EX_PROFILES: &str = "\
Examples:
  morphwing profiles                                # physical and paper: 25/50 m/s, Γ 0/0.3, the 20 maneuvers
  morphwing profiles --profiles physical,paper,fused --speeds 25 --gammas 0.3 --no-missions --out out/profiles_quick";
pub(crate) const EX_MISSION: &str = "\
Examples:
  morphwing mission list                            # every spec under mission_specs/
  morphwing mission run mission_specs/paper         # the paper's 20 maneuvers, headless
  morphwing mission run mission_specs --tag quick --feedback lqr";
pub(crate) const EX_MISSION_RUN: &str = "\
Examples:
  morphwing mission run mission_specs/paper/*.toml
  morphwing mission run mission_specs --junit out/missions.xml
  morphwing mission run mission_specs --tag quick
  morphwing mission run mission_specs/examples/hold_trim.toml --via spawn
  morphwing mission run mission_specs/examples/hold_trim.toml --via udpout:127.0.0.1:14580   # to a running serve, on its API port";
pub(crate) const EX_MISSION_LIST: &str = "\
Examples:
  morphwing mission list
  morphwing mission list mission_specs/paper
  morphwing mission list mission_specs/examples/turn_bank30_step.toml";
pub(crate) const EX_SERVE: &str = "\
Examples:
  morphwing serve                                   # one vehicle, real time
  morphwing serve --speedup 20 --tlog out/flight.tlog
  morphwing serve --vehicles 4                      # system ids 1-4, API ports 14540-14543
  morphwing serve --lockstep                        # time advances on MAV_CMD_MORPHWING_STEP
  morphwing serve --signing-passphrase secret       # MAVLink 2 signing required";
pub(crate) const EX_DIALECT: &str = "\
Examples:
  morphwing dialect                                 # print morphwing.xml
  morphwing dialect --standalone                    # without <include>, for MAVSDK load_custom_xml
  morphwing dialect --write out/dialect             # morphwing.xml + common.xml, standard.xml, minimal.xml";
