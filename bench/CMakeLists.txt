# bench: see DESIGN.md
