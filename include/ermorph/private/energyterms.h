/* The energy terms, one line each: ERM_TERM(name, Name) with ErmTermCreate_Name in
   src/energy/<name>.c. This order is the order of creation, evaluation and reporting; a term
   whose default reads another's coupling comes after it (gauss after bending, tubule after line).
   Adding a term is its file plus one line here. No include guard: expanded with different
   ERM_TERM definitions. */
ERM_TERM(bending, Bending)
ERM_TERM(gauss, Gauss)
ERM_TERM(tension, Tension)
ERM_TERM(line, Line)
ERM_TERM(tubule, Tubule)
ERM_TERM(selfavoid, Selfavoid)
ERM_TERM(pressure, Pressure)
ERM_TERM(tubule_bending, TubuleBending)
ERM_TERM(edge_bending, EdgeBending)
