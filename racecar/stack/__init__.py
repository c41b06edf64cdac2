"""Running a stack: the router, the services as processes (forked warm), their health, hosts of their own."""
