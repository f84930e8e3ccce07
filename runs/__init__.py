"""What the project ships to fly: scenarios/*.toml and sweeps/*.toml (package data, so a
wheel finds them by name too). Run folders also go under a runs/ folder, of the working
directory, and are not part of the package."""
