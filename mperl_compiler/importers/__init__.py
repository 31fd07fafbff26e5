"""Other tools' robot descriptions in: each importer turns one format into ``.mperl`` source."""
