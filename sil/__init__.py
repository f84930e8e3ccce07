"""The application: scenario files, the launcher, the fleet of processes, packs and the
fork server, the run folder and its metrics and figures."""
