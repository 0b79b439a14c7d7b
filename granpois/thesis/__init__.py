"""The thesis reproduction: its findings checked against our sweeps, the investigations of each disagreement
and the report docs/THESIS.md (`make thesis`)."""
