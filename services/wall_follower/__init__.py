"""Wall follower: the seed's PD steering law (`controller`, pure) publishing
drive/nav_0 for every wall estimate (`node`)."""
