"""Looking at runs: traces, channels for Rerun, the recorder, replay, figures and reports."""
