/* State of the path twin beyond its FMI variables: the discrete states of its model-exchange
 * interface (part of ModelValues, so FMU state get/set/serialise copies them too). */
#ifndef PATH_STATE_H
#define PATH_STATE_H

typedef struct {
    long flow_index;   /* index of the flow schedule's current value (jumps passed) */
    int done;          /* the motion has ended: the commands at rest */
} TwinState;

#endif
