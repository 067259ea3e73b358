"""The study: closed-loop trials, sweeps over latencies and methods, executors, records, tables, figures."""
