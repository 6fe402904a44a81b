# Schwarz P: relative area error against CPU time, ermorph and Surface Evolver 2.70a
# (bench/se_schwarzp.sh output).
# usage: gnuplot -e "csv='bench/se_schwarzp.csv'; out='docs/se_error_time.png'" examples/plot_se.gp
if (!exists("csv")) csv = 'bench/se_schwarzp.csv'
if (!exists("out")) out = 'docs/se_error_time.png'
set terminal pngcairo size 800,560 font ",11"
set output out
set datafile separator ","
set logscale xy
set format x "10^{%L}"; set format y "10^{%L}"
set xlabel "CPU seconds, from the coarse start (median)"; set ylabel "relative error of area/L^2"
set title "Schwarz P, volume fraction 1/2: error against time"
set key top right
set grid
plot csv using (strcol(1) eq "ermorph" ? $5 : NaN):4 with linespoints pt 7 lw 2 title "ermorph", \
     csv using (strcol(1) eq "se_measured" ? $5 : NaN):4 with linespoints pt 5 title "Surface Evolver 2.70a, measured here", \
     csv using (strcol(1) eq "se_published" ? $5 : NaN):4 with linespoints pt 4 dt 2 title "Surface Evolver 2.70a, issue 15's quiet-machine table"
