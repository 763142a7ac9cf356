"""The TUI's screens, one per area of work: library, demonstrate, grasp selection, editor, run, help,
and the small dialogs."""
