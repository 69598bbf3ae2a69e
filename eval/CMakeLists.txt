# Evaluation tools (magpie_eval_*): they print the figures of docs/results.md. Above components
# and sim, below test; never linked into a flight component.
magpie_add_subdirectories()
