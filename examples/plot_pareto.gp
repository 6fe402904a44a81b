# Relaxation speed against error (bench/relax.sh output): one panel per case, one series per TAO
# type, refinement levels along each line; Surface Evolver 2.70a's numbers for comparison.
# usage: gnuplot -e "csv='bench/relax.csv'; out='docs/relax_pareto.png'" examples/plot_pareto.gp
if (!exists("csv")) csv = 'bench/relax.csv'
if (!exists("out")) out = 'docs/relax_pareto.png'
set terminal pngcairo size 1500,480 font ",10"
set output out
set datafile separator ","
set logscale xy
set format x "10^{%L}"; set format y "10^{%L}"
set xlabel "relative error"; set ylabel "wall time of the relaxation, s (median)"
set key top right
set grid
types = "nls ntr lmvm blmvm bncg"
# Surface Evolver 2.70a's numbers (the issue): error, cumulative CPU seconds
$SEP << EOD
4.3e-4,4.2
1.1e-4,20.9
2.7e-5,136
EOD
$SES << EOD
1.8e-4,9.0
4.6e-5,50
EOD
set multiplot layout 1,3
do for [c in "schwarzp sphere tube"] {
  set title (c eq "schwarzp" ? "Schwarz P area/L^2" : (c eq "sphere" ? "sphere bending vs 8 pi kappa (cube.fe, V = 1)" : "tube radius vs sqrt(kappa/2mu)"))
  if (c eq "schwarzp") {
    plot for [t in types] csv using (strcol(1) eq c && strcol(2) eq t ? $5 : NaN):6 with linespoints title t, \
         $SEP using 1:2 with points pt 7 ps 1.5 lc rgb "black" title "Surface Evolver 2.70a"
  } else {
    if (c eq "sphere") {
      plot for [t in types] csv using (strcol(1) eq c && strcol(2) eq t ? $5 : NaN):6 with linespoints title t, \
           $SES using 1:2 with points pt 7 ps 1.5 lc rgb "black" title "Surface Evolver 2.70a (Newton)"
    } else {
      plot for [t in types] csv using (strcol(1) eq c && strcol(2) eq t ? $5 : NaN):6 with linespoints title t
    }
  }
}
unset multiplot
