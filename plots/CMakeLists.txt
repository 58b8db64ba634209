# plots/: figure definitions
