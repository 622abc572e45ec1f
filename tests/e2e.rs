// End-to-end tests of the `dancebot` binary.
