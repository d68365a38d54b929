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
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "summarize" -d 'Merge the summary.json files of fuse output folders into one table'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "completions" -d 'Print a shell completion script'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "man" -d 'Write the man pages (for packaging; committed under man/)'
complete -c rcv-est -n "__fish_rcv_est_needs_command" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand fuse" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l truth -d 'Reference trajectory: truth CSV (t, lat, lon, ...), NMEA 0183 (GGA/RMC) or VBOX .vbo' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l max-cep -d 'Exit 3 when the CEP of eq. 2.37 (`cep_m`) exceeds M metres' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l max-rms -d 'Exit 3 when the horizontal RMS (DRMS, `rms_m`) exceeds M metres' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l offset-range -d 'Half-width of the --estimate-offset search, seconds' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l max-gap -d 'Skip reference epochs that fall in a gap of the EST longer than S seconds' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l mapping -d 'Column mapping file (TOML) for the reference and GPS CSVs' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l json -d 'Print SPEC section 5\'s JSON object (an array of them for several ESTs)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l vx -d 'Also report the RMS of the body longitudinal velocity error (m/s)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l vy -d 'Also report the RMS of the body lateral velocity error (m/s)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l yaw-rate -d 'Also report the RMS of the yaw-rate error (rad/s)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -l estimate-offset -d 'Find the time shift of each EST (within ±--offset-range) that minimises the position RMS; report it as time_offset_s and score after the shift'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand cep" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -s o -l output -d 'Output directory' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand plot" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand report" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -l scenario -d 'Manoeuvre: straight-uturn, slalom or circle' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -s o -l output -d 'Output directory' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand simulate" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -l max-gaps -d 'How many gaps to list per stream in the table (all in JSON)' -r
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -l mapping -d 'Column/topic mapping file (TOML) for logs whose file names, headers, units or topics differ from the SPEC\'s (see docs/mapping.md)' -r -F
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -l json -d 'Print one JSON object (keys documented in the crate docs of `rcv_est::inspect`)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -l skip-bad-rows -d 'Skip (and count in the warnings) rows or messages that do not parse'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand inspect" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand eval" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -s h -l help -d 'Print help'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand tune" -s V -l version -d 'Print version'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand summarize" -s q -l quiet -d 'Print nothing but errors; no progress bars'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand summarize" -s v -l verbose -d 'More detail on stderr (repeat for more)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand summarize" -s h -l help -d 'Print help'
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
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune summarize completions man help" -f -a "fuse" -d 'Run the estimator on one or more logs'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune summarize completions man help" -f -a "cep" -d 'Accuracy of trajectories against a reference (CEP, RMS, ...)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune summarize completions man help" -f -a "plot" -d 'PNG figures of an estimate against a reference'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune summarize completions man help" -f -a "report" -d 'Self-contained HTML/Markdown/JSON report of a run'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune summarize completions man help" -f -a "simulate" -d 'Write a simulated log with its reference'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune summarize completions man help" -f -a "inspect" -d 'What is in a log: streams, rates, time span, gaps, bad rows'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune summarize completions man help" -f -a "eval" -d 'Accuracy evaluation: simulate → fuse → cep over manoeuvres and seeds'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune summarize completions man help" -f -a "tune" -d 'Fit the noise parameters of the config from a log'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune summarize completions man help" -f -a "summarize" -d 'Merge the summary.json files of fuse output folders into one table'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune summarize completions man help" -f -a "completions" -d 'Print a shell completion script'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune summarize completions man help" -f -a "man" -d 'Write the man pages (for packaging; committed under man/)'
complete -c rcv-est -n "__fish_rcv_est_using_subcommand help; and not __fish_seen_subcommand_from fuse cep plot report simulate inspect eval tune summarize completions man help" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
