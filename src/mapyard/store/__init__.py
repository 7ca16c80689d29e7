"""The service's store: metadata database (``db``, ``migrate``, ``migrations/``), content-addressed
blobs (``blobs``), RDF descriptions (``rdf``) and crash recovery (``recovery``)."""
