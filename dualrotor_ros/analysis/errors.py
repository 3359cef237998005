"""The one exception the analysis raises for bad or insufficient input."""


class AnalysisError(ValueError):
    """A recording or an argument cannot give the asked result.

    The message says what is missing and what would be needed, so the CLI can print it as is.
    """
