"""Placeholder: replaced by the MCAP analysis module (railpad-sim analyze)."""


def register(sub):
    pass
