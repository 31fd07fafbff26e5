/* The node firmware for an ATmega328P: the configuration of node NODE_ADDRESS from the
 * robot header (ROBOT_HEADER_STR), and the main loop.
 */
#include <avr/interrupt.h>

#include "hal.h"
#include "node.h"
#include ROBOT_HEADER_STR

#ifndef NODE_ADDRESS
#error "build with NODE=<bus address>"
#endif
#if NODE_ADDRESS < 1 || NODE_ADDRESS > MPERL_NODE_COUNT
#error "NODE is not a bus address of this robot (1..MPERL_NODE_COUNT)"
#endif

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)

static const mperl_node_config_t config = CAT(MPERL_NODE_, NODE_ADDRESS);
static node_t node;

int main(void)
{
    hal_init();
    node_init(&node, &config, hal_reset_was_watchdog(), hal_millis());
    node_attach(&node);
    hal_motor_enable(MPERL_IS_STEPPER(config.kind));
    hal_watchdog_start();
    sei();
    for (;;) {
        node_service(&node);
    }
}
