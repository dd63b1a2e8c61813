"""``railpad-sim`` and its subcommands (:mod:`railpad_sim.cli.main`); nothing below imports it."""
