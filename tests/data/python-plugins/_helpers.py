"""Not a plugin: a private module beside plugins (its name begins with `_`), skipped by the
plugin path."""
