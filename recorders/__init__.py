"""Getting runs into logs: the MCAP log writer and the recorders built on it."""
