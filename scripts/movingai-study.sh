#!/bin/sh
# The paper's study on three MovingAI benchmark maps, a quarter of each map's obstacles dynamic
# (docs/movingai-study.md), and the warehouse again with --keep-connected. Run from the
# repository root; results in results/movingai/.
# Smaller than the paper's study (8 rates, 20 simulations; the warehouse 6 rates and 10
# simulations) so that each map takes at most a few minutes on two cores.
set -e
RHOPLAN=${RHOPLAN:-"cargo run --release --quiet --"}
MAPS=tests/data/maps
OUT=results/movingai
$RHOPLAN paper --map $MAPS/random-32-32-20.map --dynamic-share 25 --robots 30 --steps 150 \
    --rates 0,0.4,1,2,5,10,30,60 --sims 20 --out $OUT/random-32-32-20
$RHOPLAN paper --map $MAPS/room-64-64-8.map --dynamic-share 25 --robots 40 --steps 200 \
    --rates 0,0.4,1,2,5,10,30,60 --sims 20 --out $OUT/room-64-64-8
$RHOPLAN paper --map $MAPS/warehouse-10-20-10-2-1.map --dynamic-share 25 --robots 30 --steps 200 \
    --rates 0,0.4,2,5,30,60 --sims 10 --out $OUT/warehouse-10-20-10-2-1
$RHOPLAN paper --map $MAPS/warehouse-10-20-10-2-1.map --dynamic-share 25 --robots 30 --steps 200 \
    --rates 0,0.4,2,5,30,60 --sims 10 --keep-connected --out $OUT/warehouse-10-20-10-2-1-connected
