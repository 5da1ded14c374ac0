"""The `bsn` command line: a thin Typer layer over the bsn library (installed as `bsn_cli`)."""
