"""The Textual terminal UI: demonstrate, adapt and re-run programs."""
