/* Everything the meniscus linear-algebra layer binds: petscksp.h pulls in
 * petscpc.h, petscmat.h (incl. MatPartitioning), petscvec.h, petscis.h and
 * petscsys.h (options, malloc, logging, error handling). */
#include <petscsys.h>
#include <petsclog.h>
#include <petscis.h>
#include <petscvec.h>
#include <petscmat.h>
#include <petscpc.h>
#include <petscksp.h>
