"""Contact laws (kind ``contact``): element-element interaction of pairs not (or no longer)
linked."""
