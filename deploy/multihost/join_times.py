# The join times of a two-host run (two-hosts-on-one-machine.sh), from its logs, appended to a CSV:
#   python3 deploy/multihost/join_times.py STEPS runs/two-hosts results/multihost/join.csv
# join_s: the learner host's gateway listening -> the actor host joined; link_up_s: -> its link up.
import sys, datetime, os
steps, base, out = sys.argv[1], sys.argv[2], sys.argv[3]
t = lambda l: datetime.datetime.fromisoformat(l[:26])
gw = open(f"{base}/learner/logs/gateway.log").read().splitlines()
listen = next(t(l) for l in gw if "listening on" in l)
connected = next(t(l) for l in gw if "is connected" in l)
joined = next(t(l) for l in open(f"{base}/actors.log").read().splitlines() if "joined run" in l)
new = not os.path.exists(out)
with open(out, "a") as f:
    if new: f.write("steps,join_s,link_up_s\n")
    f.write(f"{steps},{(joined-listen).total_seconds():.3f},{(connected-listen).total_seconds():.3f}\n")
