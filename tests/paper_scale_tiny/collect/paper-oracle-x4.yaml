# Tiny settings for tests/test_paper_scale_script.py: the second row's set, twice the first's.
target: 8
