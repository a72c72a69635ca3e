"""Analysis of stored results: metrics (pure functions of the time series), figures (they only draw),
the paper's claims and tolerances, the reproduction and step-check jobs, and the report.
"""
