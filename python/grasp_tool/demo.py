"""Quick-start demo: a hull of a built-in example (until the grasp search exists)."""
