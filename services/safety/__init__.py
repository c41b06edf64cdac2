"""Safety controller: the seed's fixed-threshold emergency stop (`policy`,
pure), reading `scan` directly and publishing stops on drive/safety (`node`)."""
