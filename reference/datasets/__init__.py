"""The datasets: null-space designs, simulated scans, the suites and the dataset document format."""
