# Print an optspec for argparse to handle cmd's options that are independent of any subcommand.
function __fish_rcv_est_global_optspecs
    string join \n q/quiet v/verbose h/help V/version
end

function __fish_rcv_est_needs_command
    # Figure out if the current invocation already has a command.
    set -l cmd (commandline -opc)
    set -e cmd[1]
    argparse -s (__fish_rcv_est_global_optspecs) -- $cmd 2>/dev/null
    or return
    if set -q argv[1]
        # Also print the command, so this can be used to figure out what it is.
        echo $argv[1]
        return 1
    end
    return 0
end

function __fish_rcv_est_using_subcommand
    set -l cmd (__fish_rcv_est_needs_command)
    test -z "$cmd"
    and return 1
    contains -- $cmd[1] $argv
end

complete -c rcv-est -n "__fish_rcv_est_needs_command" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "fuse" -d 'Run the estimator on one or more logs'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "cep" -d 'Accuracy of trajectories against a reference (CEP, RMS, ...)'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "plot" -d 'PNG figures of an estimate against a reference'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "report" -d 'Self-contained HTML/Markdown/JSON report of a run'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "simulate" -d 'Write a simulated log with its reference'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "inspect" -d 'What is in a log: streams, rates, time span, gaps, bad rows'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "eval" -d 'Accuracy evaluation: simulate → fuse → cep over manoeuvres and seeds'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "tune" -d 'Fit the noise parameters of the config from a log'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "calibrate" -d 'Fit the vehicle file (tyres, inertia, steering, IMU mounting) to logs'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "summarize" -d 'Merge the summary.json files of fuse output folders into one table'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "completions" -d 'Print a shell completion script'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "man" -d 'Write the man pages (for packaging; committed under man/)'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -s o -l output -d 'Output directory (one log: the files go here; several: one sub-folder per log)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l vehicle -d 'Vehicle: `rcv` (default, Table 3.1), `rav4`, or a TOML file' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l method -d 'Estimation method (overrides the config\'s `method`)' -r -f -a "rcv-est\t'rcv-est\'s pipeline (vx as a state, sensor errors estimated)'
thesis\t'The thesis as written (eq. 3.4–3.5 vx, course as heading)'"
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l config -d 'Estimator configuration (TOML); see `--print-config`' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l gps-latency -d 'GPS latency, s: a fix stamped t is the position at t − S. Default: estimated from the log' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l truth -d 'Reference trajectory (truth CSV, NMEA, VBO): adds the accuracy to summary.json. `auto`: each LOG\'s own reference (its directory\'s truth.csv, or its /truth topic); a file named auto is `./auto`' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l output-point -d 'The body point estimates.csv describes: the CoG, the GPS antenna or the reference ([mounting] of the vehicle file)' -r -f -a "cog\t'The centre of gravity'
gps\t'The GPS antenna (`gps_antenna_position_m`)'
reference\t'The reference\'s point (`reference_position_m`)'"
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l truth-time-offset -d 'Seconds added to the reference\'s time stamps (a reference on another clock, e.g. an NMEA or VBOX file in time of day)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l start -d 'Fuse only from this time on, s, on the log\'s own clock (its `t`; see `inspect`)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l end -d 'Fuse only up to this time, s, on the log\'s own clock' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l format -d 'Output formats, comma-separated' -r -f -a "csv\t'estimates.csv (always written)'
mcap\t'estimates.mcap for Foxglove'
tum\t'estimates.tum for evo (and reference.tum with --truth)'
geojson\t'estimates.geojson for a map: the estimate as a LineString, the fixes as points'
kml\t'estimates.kml for Google Earth: the estimate as a LineString, the fixes as points'"
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -s j -l jobs -d 'Logs processed in parallel' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l mapping -d 'Column/topic mapping file (TOML) for logs whose file names, headers, units or topics differ from the SPEC\'s (see docs/mapping.md)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l print-config -d 'Print the effective configuration as TOML and exit'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l smooth -d 'Run the RTS smoothers (the default)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l no-smooth -d 'Forward filters only'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l force -d 'Overwrite existing outputs'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l json -d 'Print the summaries as JSON on stdout (one object, or an array for several logs)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l report -d 'Also write the report (report.html, report.md, report.json) into each output folder'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l strict -d 'Exit 3 when any log\'s summary has a warning (input or estimate self-checks, gaps, ...): a gate for CI. A batch still fuses every log'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l skip-bad-rows -d 'Skip (and count in the warnings) rows or messages that do not parse'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -l strict-nmea -d 'Refuse an NMEA or VBO reference (--truth) at its first bad or checksum-less GGA/RMC sentence or bad VBO row (by default it is skipped with a warning)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l truth -d 'Reference trajectory: truth CSV (t, lat, lon, ...), NMEA 0183 (GGA/RMC) or VBOX .vbo' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l max-cep -d 'Exit 3 when the CEP of eq. 2.37 (`cep_m`) exceeds M metres' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l max-rms -d 'Exit 3 when the horizontal RMS (DRMS, `rms_m`) exceeds M metres' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l offset-range -d 'Half-width of the --estimate-offset search, seconds' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l max-gap -d 'Skip reference epochs that fall in a gap of the EST longer than S seconds (default: 3 × the EST\'s median sample period)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l truth-time-offset -d 'Seconds added to the reference\'s time stamps (a reference on another clock, e.g. an NMEA or VBOX file in time of day)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l mapping -d 'Column mapping file (TOML) for the reference and GPS CSVs' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l by -d 'Also give the statistics per part of each EST: `--by N`, per window of N seconds from its start; `--by outage`, per outage of the GPS fixes and per stretch of fixes between (a table per EST; a `segments` array in --json)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l gps -d 'The GPS fixes whose outages `--by outage` uses: a gps.csv, NMEA or VBO file, or a log (directory or .mcap). Default: the EST itself when it is a GPS or reference file; for an estimates.csv, the log named by the summary.json beside it' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l json -d 'Print SPEC section 5\'s JSON object (an array of them for several ESTs)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l vx -d 'Also report the RMS of the body longitudinal velocity error (m/s)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l vy -d 'Also report the RMS of the body lateral velocity error (m/s)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l yaw-rate -d 'Also report the RMS of the yaw-rate error (rad/s)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l yaw -d 'Also report the RMS of the heading error (degrees, wrapped to ±180°)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l beta -d 'Also report the RMS of the side-slip error β = atan2(vy, vx) (degrees), over the epochs where the reference moves faster than 3 m/s'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l estimate-offset -d 'Find the time shift of each EST (within ±--offset-range) that minimises the position RMS; report it as time_offset_s and score after the shift'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l strict-nmea -d 'Refuse an NMEA or VBO file at its first bad or checksum-less GGA/RMC sentence or bad VBO row (by default it is skipped with a warning)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -l truth -d 'Reference trajectory CSV (t, lat, lon [, alt, vx, vy, yaw, yaw_rate]); without it, only the figures that need no reference are drawn' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -l log -d 'The log the estimate came from, for its raw GPS fixes (and its own reference when --truth is not given); or just a gps.csv file' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -s o -l output -d 'Output directory' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -l dpi -d 'Resolution in dots per inch; text and lines scale with it (96 = nominal)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -l size -d 'Figure size in pixels, WIDTHxHEIGHT' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -l error-range -d 'Fixed colour range of the horizontal error on the trajectory, metres (default: 0 to the 99th percentile)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -l force -d 'Overwrite existing figures'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -l svg -d 'Draw the figures as SVG (vector, for papers) instead of PNG (`report`: the HTML embeds them, the Markdown links figures/*.svg)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l truth -d 'Reference trajectory for the accuracy table and the error figures (default: truth.csv in the folder, else the log\'s own reference)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l log -d 'The log, for the raw GPS fixes (default: summary.json\'s `log`)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l dpi -d 'Resolution in dots per inch; text and lines scale with it (96 = nominal)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l size -d 'Figure size in pixels, WIDTHxHEIGHT' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l error-range -d 'Fixed colour range of the horizontal error on the trajectory, metres (default: 0 to the 99th percentile)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -s o -l output -d 'With a LOG: where `fuse` writes its outputs and the report' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l vehicle -d 'Vehicle: `rcv` (default, Table 3.1), `rav4`, or a TOML file' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l method -d 'Estimation method (overrides the config\'s `method`)' -r -f -a "rcv-est\t'rcv-est\'s pipeline (vx as a state, sensor errors estimated)'
thesis\t'The thesis as written (eq. 3.4–3.5 vx, course as heading)'"
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l config -d 'With a LOG: the estimator configuration (TOML)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l gps-latency -d 'With a LOG: the GPS latency, s (default: estimated)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l mapping -d 'Column/topic mapping file (TOML) for logs whose file names, headers, units or topics differ from the SPEC\'s (see docs/mapping.md)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l force -d 'Overwrite an existing report and redraw the figures'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l svg -d 'Draw the figures as SVG (vector, for papers) instead of PNG (`report`: the HTML embeds them, the Markdown links figures/*.svg)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l no-smooth -d 'With a LOG: forward filters only'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l skip-bad-rows -d 'Skip (and count in the warnings) rows or messages that do not parse'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -l strict-nmea -d 'Refuse an NMEA or VBO reference (--truth) at its first bad or checksum-less GGA/RMC sentence or bad VBO row (by default it is skipped with a warning)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l scenario -d 'Manoeuvre' -r -f -a "straight-uturn\t'Straight, a U-turn, straight back (more U-turns with --duration)'
slalom\t'Slalom through cones 24 m apart at 10 m/s (more passes with --duration)'
circle\t'Circle of 20 m radius at 8 m/s, 3 laps (more with --duration)'"
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -s o -l output -d 'Output directory (with --format mcap: a .mcap file, or a directory for log.mcap)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l seed -d 'Seed of the random number generators (same seed, same files)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l vehicle -d 'Vehicle: rcv, rav4 or a TOML file' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l duration -d 'Repeat the manoeuvre until the log lasts about this long, s (1–86400; memory grows with it, ~1 GB a day)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l gps-latency -d 'GPS latency: a fix stamped t reports the position at t − S, s (0–5)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l gps-outliers -d 'Fraction of GPS fixes that jump 20–50 m (0–1)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l gps-outage -d 'No GPS fixes stamped from FROM to TO seconds after the log\'s start (repeatable)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l wheel-radius-error -d 'Effective rolling radius over the vehicle\'s tyre radius, minus 1 (−0.5–0.5)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l gyro-bias -d 'Constant bias of the yaw-rate gyro, rad/s (−0.1–0.1)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l imu-rate -d 'IMU sample rate, Hz (1–1000; phones: 10)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l gps-rate -d 'GPS fix rate, Hz (0.1–50; phones: 1)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l gps-course-lag -d 'GPS course and speed lag the position by S: a fix stamped t reports the position at t − latency and course and speed at t − latency − S, s (0–5)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l hacc-scale -d 'The `hacc` written is F × the true 1-σ horizontal error per axis (0.1–10; phones report ~2–3×)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l gps-start-offset -d 'The GPS stream starts S before the others: IMU, wheel and steering samples stamped before the first fix + S are dropped (fixes, road and truth kept), s (0–10)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l imu-position -d 'The simulated IMU sits at X,Y,Z from the CoG (x forward, y left, z up), m (±20; default: the vehicle file\'s [mounting])' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l imu-rotation-deg -d 'The simulated IMU\'s axes are turned by roll, pitch, yaw (z-y-x) from the body\'s, degrees (±180; default: the file\'s)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l gps-antenna -d 'The simulated GPS antenna sits at X,Y,Z from the CoG, m (±20; default: the file\'s)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l cornering-scale -d 'The simulated car\'s cornering stiffness (both axles) is F × the vehicle file\'s (0.2–5)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l mass-scale -d 'The simulated car\'s mass and yaw inertia are F × the vehicle file\'s (0.2–5)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l cruise-speed -d 'Cruise speed of the manoeuvre, m/s (1–40; default: the scenario\'s, 10, circle 8); the profile\'s lateral-acceleration limit rises to let the circle be driven at it' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l circle-radius -d 'Radius of the circle scenario, m (5–500; default 20): steady cornering at speed²/radius' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l format -d 'Output format' -r -f -a "csv\t'A directory of CSV files (SPEC section 2)'
mcap\t'One MCAP file (SPEC section 3)'"
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l single-speed -d 'One vehicle speed (the rear wheels\' mean, rad/s) in all four wheel columns, as phone and OBD logs have'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l no-hacc -d 'Write no `hacc`: no column in gps.csv, no field (unknown covariance) in MCAP'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l ros2 -d 'With --format mcap: IMU and GPS as ROS 2 CDR messages'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l force -d 'Overwrite existing outputs'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -l max-gaps -d 'How many gaps to list per stream in the table (all in JSON)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -l mapping -d 'Column/topic mapping file (TOML) for logs whose file names, headers, units or topics differ from the SPEC\'s (see docs/mapping.md)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -l json -d 'Print one JSON object (keys documented in the crate docs of `rcv_est::inspect`)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -l skip-bad-rows -d 'Skip (and count in the warnings) rows or messages that do not parse'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -l strict-nmea -d 'Refuse an NMEA or VBO reference (--truth) at its first bad or checksum-less GGA/RMC sentence or bad VBO row (by default it is skipped with a warning)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -l scenario -d 'Manoeuvres to simulate (default: all three)' -r -f -a "straight-uturn\t''
slalom\t''
circle\t''"
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -l seeds -d 'Seeds, e.g. `1-5` or `1,2,7`' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -l variants -d 'Variants to compare, comma-separated' -r -f -a "default\t'The configuration as given (smoothing on by default)'
forward\t'The same without the RTS smoothers'
thesis\t'The thesis pipeline (`--method thesis`), forward only'
no-gps-bias\t'The same without the GPS bias states'
no-latency\t'The same with the GPS latency fixed at 0 s instead of estimated (a latency given in `--real` still applies to that log)'
latency-speed\t'The same with the latency also fitted to the fixes\' speed over ground (`gps.latency_from_speed`; the simulator stamps speed and position at the same epoch)'
no-gating\t'The same without GPS gating (every fix accepted, in both blocks)'
no-sensor-bias\t'The same without the sensor-error states (gyro bias, lateral accelerometer bias, wheel scale)'"
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -l config -d 'Base configuration (TOML)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -l vehicle -d 'Vehicle to simulate and estimate' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -l real -d 'Logs with a reference (truth.csv inside) to evaluate too, as DIR or DIR:VEHICLE[:LATENCY_S] (default: sample-logs/comma2k19-rav4 with the RAV4 vehicle, latency estimated, when it exists)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -l gps-latency -d 'Inject a GPS latency into the simulated logs, s' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -l gps-outliers -d 'Inject GPS outliers (fraction of fixes)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -l wheel-radius-error -d 'Inject an effective rolling-radius error (fraction)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -l gyro-bias -d 'Inject a gyro bias, rad/s' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -l no-real -d 'Do not evaluate any real log'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -l json -d 'Print the rows as JSON'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -s o -l output -d 'The tuned config (TOML), for `fuse --config`' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l vehicle -d 'Vehicle: `rcv` (default, Table 3.1), `rav4`, or a TOML file' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l method -d 'Estimation method (overrides the config\'s `method`)' -r -f -a "rcv-est\t'rcv-est\'s pipeline (vx as a state, sensor errors estimated)'
thesis\t'The thesis as written (eq. 3.4–3.5 vx, course as heading)'"
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l config -d 'Base configuration (TOML) to start from; parameters not fitted keep its values' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l gps-latency -d 'GPS latency, s (else estimated once from the log and held during the search)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l truth -d 'Reference trajectory (truth CSV, NMEA, VBO): the truth objective, and the accuracy in the report' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l objective -d 'What to minimise [default: truth with --truth, else innovations]' -r -f -a "innovations\t'Negative log-likelihood of the forward filters\' GPS innovations (no reference needed)'
truth\t'Position RMS against --truth'"
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l params -d 'Parameters to fit, comma-separated dotted config names (default: the GPS, navigation and main dynamics noises; see the README)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l max-evals -d 'Most estimator runs of the search' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l mapping -d 'Column/topic mapping file (TOML) for logs whose file names, headers, units or topics differ from the SPEC\'s (see docs/mapping.md)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l smooth -d 'Run the RTS smoothers for the truth objective (the default)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l no-smooth -d 'Forward filters only for the truth objective'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l force -d 'Overwrite an existing output file'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l json -d 'Print the report as JSON on stdout'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l strict -d 'Exit 3 when the log has a warning (reading, input self-checks): a gate for CI'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l skip-bad-rows -d 'Skip (and count in the warnings) rows or messages that do not parse'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -l strict-nmea -d 'Refuse an NMEA or VBO reference (--truth) at its first bad or checksum-less GGA/RMC sentence or bad VBO row (by default it is skipped with a warning)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -s o -l output -d 'The calibrated vehicle file (TOML), for `fuse --vehicle`' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -l vehicle -d 'Base vehicle: `rcv` (default, Table 3.1), `rav4`, or a TOML file; what the logs cannot tell is kept from it' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -l config -d 'Configuration (TOML) that `fuse` will use: its tyre and body model are the fit\'s' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -l truth -d 'Reference trajectory (truth CSV, NMEA, VBO) of the first log: reports the reference\'s own yaw offset from its vy' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -l mapping -d 'Column/topic mapping file (TOML) for logs whose file names, headers, units or topics differ from the SPEC\'s (see docs/mapping.md)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -l force -d 'Overwrite an existing output file'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -l json -d 'Print the report as JSON on stdout'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -l skip-bad-rows -d 'Skip (and count in the warnings) rows or messages that do not parse'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -l strict-nmea -d 'Refuse an NMEA or VBO reference (--truth) at its first bad or checksum-less GGA/RMC sentence or bad VBO row (by default it is skipped with a warning)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand calibrate" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand summarize" -s o -l output -d 'Write the table to FILE instead of stdout' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand summarize" -l format -d 'Table format' -r -f -a "csv\t'Comma-separated, a header line then one line per log'
json\t'`{"totals": {..}, "rows": [..]}`'"
complete -c rcv-est -n "__fish_rcv_est_using_subcommand summarize" -l html -d 'Also write the table as a self-contained HTML page' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand summarize" -l force -d 'Overwrite existing output files'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand summarize" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand summarize" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand summarize" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand summarize" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand completions" -l dir -d 'Write the bash, zsh and fish scripts into DIR instead (for packaging)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand completions" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand completions" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand completions" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand completions" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand man" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand man" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand man" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand man" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "fuse" -d 'Run the estimator on one or more logs'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "cep" -d 'Accuracy of trajectories against a reference (CEP, RMS, ...)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "plot" -d 'PNG figures of an estimate against a reference'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "report" -d 'Self-contained HTML/Markdown/JSON report of a run'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "simulate" -d 'Write a simulated log with its reference'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "inspect" -d 'What is in a log: streams, rates, time span, gaps, bad rows'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "eval" -d 'Accuracy evaluation: simulate → fuse → cep over manoeuvres and seeds'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "tune" -d 'Fit the noise parameters of the config from a log'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "calibrate" -d 'Fit the vehicle file (tyres, inertia, steering, IMU mounting) to logs'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "summarize" -d 'Merge the summary.json files of fuse output folders into one table'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "completions" -d 'Print a shell completion script'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "man" -d 'Write the man pages (for packaging; committed under man/)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune calibrate summarize completions man help" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
