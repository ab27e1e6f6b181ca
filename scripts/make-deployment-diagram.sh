#!/usr/bin/env bash
# Draws docs/deployment.svg and docs/deployment.png (graphviz, Debian's `graphviz`): many robots,
# a broker or a cluster of them, the browsers, and what crosses which TLS connection.
#   scripts/make-deployment-diagram.sh
set -euo pipefail
cd "$(dirname "$0")/.."
command -v dot >/dev/null || { echo "needs graphviz (apt-get install graphviz)" >&2; exit 1; }
dot_src=$(cat <<'DOT'
digraph deployment {
  graph [rankdir=LR, fontname="DejaVu Sans", fontsize=11, nodesep=0.4, ranksep=0.9, pad=0.2];
  node  [shape=box, style="rounded,filled", fontname="DejaVu Sans", fontsize=10, fillcolor="#ffffff", color="#5b6570"];
  edge  [fontname="DejaVu Sans", fontsize=9, color="#5b6570"];

  subgraph cluster_lab {
    label="robot hosts (one per arm)"; style="rounded"; color="#9aa3ad"; fontcolor="#1d232b";
    arm1 [label="telerobotd arm1\n(planner, real-time loop,\nits arm; lock and roles)", fillcolor="#e8f0fb"];
    arm2 [label="telerobotd arm2", fillcolor="#e8f0fb"];
    armN [label="telerobotd armN", fillcolor="#e8f0fb"];
  }

  subgraph cluster_broker {
    label="MQTT broker: one mosquitto, or a cluster\n(EMQX, HiveMQ, VerneMQ) behind one name"; style="rounded"; color="#9aa3ad";
    b1 [label="broker node 1", fillcolor="#fff4e0"];
    b2 [label="broker node 2", fillcolor="#fff4e0"];
    b1 -> b2 [dir=both, style=dashed, label="cluster\nreplication", fontsize=8, constraint=false];
  }

  subgraph cluster_watchers {
    label="watchers (any number)"; style="rounded"; color="#9aa3ad";
    fleet [label="browsers: fleet page\n(web/fleet.html)", fillcolor="#eaf6ee"];
    dash [label="dashboards, scripts\n(mosquitto_sub, a historian)", fillcolor="#eaf6ee"];
  }

  operator [label="operator's browser\nor telerobotctl", fillcolor="#fdecea"];

  arm1 -> b1 [label="mqtts (TLS, 8883): publish only\ntelemetry QoS 0, events QoS 1,\nstate + online retained, last will\nuser = robot id (ACL: write own topics)", color="#1f5fbf", fontcolor="#1f5fbf", penwidth=1.6];
  arm2 -> b1 [color="#1f5fbf", penwidth=1.6];
  armN -> b2 [color="#1f5fbf", penwidth=1.6];

  b1 -> fleet [label="wss (TLS, MQTT over WebSockets): subscribe only\n(ACL: observers read telerobot/#, write nothing)", color="#1d7a3a", fontcolor="#1d7a3a", penwidth=1.6];
  b2 -> dash [label="mqtts: subscribe only", color="#1d7a3a", fontcolor="#1d7a3a", penwidth=1.6];

  operator -> arm1 [dir=both, label="https + wss (TLS, 8443)\nto that robot only:\ncommands, lock, E-STOP,\nits own stream (token or\nsession cookie; never MQTT)", color="#b3261e", fontcolor="#b3261e", penwidth=1.6];
  fleet -> armN [style=dotted, label="https: fleet.html itself\nand the console links", fontsize=8, constraint=false];
}
DOT
)
printf '%s\n' "$dot_src" | dot -Tsvg -o docs/deployment.svg
printf '%s\n' "$dot_src" | dot -Tpng -Gdpi=110 -o docs/deployment.png
echo "docs/deployment.svg docs/deployment.png"
