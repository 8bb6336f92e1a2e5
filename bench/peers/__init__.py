"""General time-series classifiers a user might pick instead of the paper's features + SVM.

Benchmark only (bench/bench_recognition.py), written with numpy and scikit-learn. Both take
raw contact windows and see the same frame-invariant channels (`channels.py`), so that the
random base orientation of the demonstrations does not handicap them against Table I.
"""
