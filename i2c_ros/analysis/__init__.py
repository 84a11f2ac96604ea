"""Analysis of recorded runs: series, diagnostics, outcome, plots and the HTML report."""
