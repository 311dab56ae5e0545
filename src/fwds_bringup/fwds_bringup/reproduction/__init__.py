"""``fwds reproduce``: the paper's results regenerated from batch runs of the shipped
scenarios into docs/reproduction.md: the runner, the facts read from the runs, the page's
text and figures, and the paper's own data. Imports analysis, bag and scenario; never dds.
"""
