/* The penumbra command's process group: the ranks of an MPI job when the
 * command was built with MPI (cli/mpi.c) and started by an MPI launcher
 * (mpirun, mpiexec, srun --mpi=pmix), otherwise a group of one. The
 * library knows nothing of MPI: the group reaches it as a pn_comm. */
#ifndef PN_CLI_GROUP_H
#define PN_CLI_GROUP_H

#include "penumbra/penumbra.h"

#ifdef PN_HAVE_MPI
/* Joins the MPI job if a launcher started this process (MPI_Init); a
 * process started alone stays a group of one. 0, or 1 with a message. */
int group_init(int *argc, char ***argv);
/* This process's rank and the group's size (0 and 1 alone). */
int group_rank(void);
int group_size(void);
/* The group's processes on this machine (1 alone). */
int group_local_size(void);
/* Makes ctx's renders share their work with the group (nothing alone). */
void group_attach(pn_context *ctx);
/* Ends the command with exit status rc: a failure (rc != 0) of any rank of
 * a group of several ends every rank (MPI_Abort, after the message was
 * printed); otherwise MPI_Finalize. Returns rc. */
int group_finish(int rc);
#else
static inline int group_init(int *argc, char ***argv) { (void)argc, (void)argv; return 0; }
static inline int group_rank(void) { return 0; }
static inline int group_size(void) { return 1; }
static inline int group_local_size(void) { return 1; }
static inline void group_attach(pn_context *ctx) { (void)ctx; }
static inline int group_finish(int rc) { return rc; }
#endif

#endif
