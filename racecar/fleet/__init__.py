"""Several cars in one world: fleet files, fleet runs judged on ground truth, `racecar up --fleet`."""
