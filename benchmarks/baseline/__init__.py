"""Earlier implementations, kept only to benchmark the present ones against in the same run."""
