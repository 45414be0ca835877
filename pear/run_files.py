"""Names of the files in a run folder, shared by the trainer that writes them and the report that reads
them (the report must not import the trainer, which pulls in the MuJoCo environments)."""

CONFIG, METRICS, CHECKPOINT, SNAPSHOTS = "config.json", "metrics.jsonl", "checkpoint.pt", "snapshots"
#: the env options the run trained and evaluated with (from the demo file), for reports to tell variants apart
ENV_FILE = "env.json"
#: where the run came from: revision, library versions, machine (one entry per start; pear.provenance)
PROVENANCE = "provenance.json"
