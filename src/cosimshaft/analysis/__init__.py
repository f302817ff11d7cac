"""Post-processing: spectra, non-uniformity, lag rate, plots."""
