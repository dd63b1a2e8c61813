"""Placeholder: replaced by the sweep launcher (railpad-sim sweep)."""


def register(sub):
    pass
