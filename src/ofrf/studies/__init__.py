"""The thesis studies (published numbers, our recomputation, the comparison)."""
