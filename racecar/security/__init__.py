"""The bus's security: role credentials, TLS certificates, and what the router's access control refused."""
