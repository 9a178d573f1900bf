"""Point files, NIST's .ds and .fit files."""
