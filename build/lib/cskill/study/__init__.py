"""The generalization study: runs (``runs``), the test grid (``grid``), statistics (``stats``),
behaviour analysis (``behaviour``), figures and report (``report``), and the steps in order (``pipeline``)."""
